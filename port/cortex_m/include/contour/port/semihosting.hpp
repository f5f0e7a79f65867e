// ARM semihosting: the firmware's only channel to the outside world under QEMU or a
// debug probe. It is used instead of newlib's stdio because printf pulls in malloc,
// and instead of a UART because QEMU's semihosting exit status reaches the host shell,
// so a test can fail by the image's own verdict.
//
// A semihosting call is `bkpt 0xAB` with the operation in r0 and its argument in r1.
// Without a debugger (or QEMU's -semihosting) attached, bkpt escalates to HardFault:
// these images are for QEMU and the bench, not for a robot cell.
#pragma once

#include <cstdint>

namespace contour::port {

// Operation numbers from "Semihosting for AArch32 and AArch64", version 3.0.
enum class SemihostingOp : std::uint32_t {
  write0 = 0x04,         // r1 = NUL-terminated string, written to the debug console
  exit = 0x18,           // r1 = reason; A32/T32 cannot pass an exit status this way
  exit_extended = 0x20,  // r1 = {reason, status}: the status reaches QEMU's exit code
};

// Writes a NUL-terminated string to the debug console, unbuffered.
void semihosting_write0(const char* text);

// Ends the program with `status` as the host's exit code. Never returns: if the
// debugger ignores the request, the core parks in a breakpoint loop.
[[noreturn]] void semihosting_exit(int status);

}  // namespace contour::port
