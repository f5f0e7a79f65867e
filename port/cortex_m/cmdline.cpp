#include <contour/port/cmdline.hpp>

namespace contour::port {

bool semihosting_cmdline(char* buffer, std::uint32_t size) {
  if (buffer == nullptr || size < 2u) return false;
  buffer[0] = '\0';
  // {buffer, length in/out}; r0 = 0 on success (Semihosting v3.0, SYS_GET_CMDLINE).
  // The block holds the buffer address as a 32-bit word (the target is ILP32).
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast)
  volatile std::uint32_t block[2] = {reinterpret_cast<std::uint32_t>(buffer), size};
  std::uint32_t result = 0;
  asm volatile(
      "mov r0, #0x15\n\t"
      "mov r1, %[block]\n\t"
      "bkpt 0xAB\n\t"
      "mov %[result], r0"
      : [result] "=r"(result)
      : [block] "r"(block)
      : "r0", "r1", "memory");
  if (result != 0u || block[1] >= size) {
    buffer[0] = '\0';
    return false;
  }
  buffer[block[1]] = '\0';
  return true;
}

}  // namespace contour::port
