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

std::int32_t semihosting_open_read(const char* path) {
  std::uint32_t length = 0;
  while (path[length] != '\0') ++length;
  constexpr std::uint32_t mode_rb = 1;  // fopen modes in the order r, rb, r+, r+b, w, ...
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the call takes addresses as words
  const std::uint32_t block[3] = {reinterpret_cast<std::uint32_t>(path), mode_rb, length};
  return static_cast<std::int32_t>(semihosting_call(SemihostingOp::open, block));
}

std::int32_t semihosting_read(std::int32_t handle, char* buffer, std::int32_t length) {
  if (length <= 0) return 0;
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the call takes addresses as words
  const std::uint32_t block[3] = {static_cast<std::uint32_t>(handle), reinterpret_cast<std::uint32_t>(buffer),
                                  static_cast<std::uint32_t>(length)};
  const auto not_read = static_cast<std::int32_t>(semihosting_call(SemihostingOp::read, block));
  return not_read < 0 || not_read > length ? -1 : length - not_read;
}

bool semihosting_seek(std::int32_t handle, std::int32_t position) {
  const std::uint32_t block[2] = {static_cast<std::uint32_t>(handle), static_cast<std::uint32_t>(position)};
  return semihosting_call(SemihostingOp::seek, block) == 0;
}

void semihosting_close(std::int32_t handle) {
  const std::uint32_t block[1] = {static_cast<std::uint32_t>(handle)};
  static_cast<void>(semihosting_call(SemihostingOp::close, block));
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
