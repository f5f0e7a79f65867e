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
  open = 0x01,           // r1 = {path, mode, path length}: a handle, or -1
  close = 0x02,          // r1 = {handle}: 0, or -1
  write0 = 0x04,         // r1 = NUL-terminated string, written to the debug console
  read = 0x06,           // r1 = {handle, buffer, length}: the bytes NOT read (0: all of them)
  seek = 0x0A,           // r1 = {handle, absolute position}: 0, or negative
  exit = 0x18,           // r1 = reason; A32/T32 cannot pass an exit status this way
  exit_extended = 0x20,  // r1 = {reason, status}: the status reaches QEMU's exit code
};

// Writes a NUL-terminated string to the debug console, unbuffered.
void semihosting_write0(const char* text);

// A file of the debugger's host, opened for reading in binary ("rb"): its handle, or -1.
[[nodiscard]] std::int32_t semihosting_open_read(const char* path);
// Reads up to `length` bytes at the file's position: the bytes read, or -1.
[[nodiscard]] std::int32_t semihosting_read(std::int32_t handle, char* buffer, std::int32_t length);
// Moves the file's position to `position` bytes from its start: false on failure.
[[nodiscard]] bool semihosting_seek(std::int32_t handle, std::int32_t position);
void semihosting_close(std::int32_t handle);

// Ends the program with `status` as the host's exit code. Never returns: if the
// debugger ignores the request, the core parks in a breakpoint loop.
[[noreturn]] void semihosting_exit(int status);

}  // namespace contour::port
