// The program's command line from the debugger: semihosting SYS_GET_CMDLINE (0x15).
// Under QEMU it is the -kernel path followed by the words of -append "..." (or the
// arg= items of -semihosting-config), separated by single spaces.
#pragma once

#include <cstdint>

namespace contour::port {

// Copies the command line, NUL-terminated, into buffer[0 .. size-1]. False when the
// host refuses the call or the line does not fit (the buffer is then "").
[[nodiscard]] bool semihosting_cmdline(char* buffer, std::uint32_t size);

}  // namespace contour::port
