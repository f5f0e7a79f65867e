#include <contour/port/semihosting.hpp>

namespace contour::port {
namespace {

std::uint32_t semihosting_call(SemihostingOp op, const void* argument) {
  std::uint32_t result = 0;
  // r0 and r1 are clobbers, so the compiler cannot place an input there and have the
  // first mov overwrite the second operand.
  asm volatile(
      "mov r0, %[op]\n\t"
      "mov r1, %[argument]\n\t"
      "bkpt 0xAB\n\t"
      "mov %[result], r0"
      : [result] "=r"(result)
      : [op] "r"(static_cast<std::uint32_t>(op)), [argument] "r"(argument)
      : "r0", "r1", "memory");
  return result;
}

// Reason codes of SYS_EXIT (ADP_Stopped_*).
constexpr std::uint32_t application_exit = 0x20026;
constexpr std::uint32_t run_time_error_unknown = 0x20023;

}  // namespace

void semihosting_write0(const char* text) {
  static_cast<void>(semihosting_call(SemihostingOp::write0, text));
}

void semihosting_exit(int status) {
  const std::uint32_t block[2] = {application_exit, static_cast<std::uint32_t>(status)};
  static_cast<void>(semihosting_call(SemihostingOp::exit_extended, block));
  // A host without SYS_EXIT_EXTENDED returns here: plain SYS_EXIT can at least tell
  // success from failure.
  const std::uint32_t reason = status == 0 ? application_exit : run_time_error_unknown;
  // SYS_EXIT takes the reason itself in r1, not a pointer to it.
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast,performance-no-int-to-ptr)
  static_cast<void>(semihosting_call(SemihostingOp::exit, reinterpret_cast<const void*>(reason)));
  for (;;) {
    asm volatile("wfi");
  }
}

}  // namespace contour::port
