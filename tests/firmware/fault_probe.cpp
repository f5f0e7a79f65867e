// Fault probe: the image must end in its fault handler, which prints a FAULT line
// and exits with 128 + the exception number (port/cortex_m/fault.cpp), or in abort().
#include <contour/port/console.hpp>

#include <array>
#include <cstdint>

namespace {

#if defined(CONTOUR_PROBE_STACK_OVERFLOW)
// A frame larger than the whole 2 KB stack. Written from its top down, the writes
// reach the stack guard at the bottom of RAM (the stack sits there; the MPU forbids its
// lowest 32 bytes) and fault before they could reach .data or .bss, on every board.
[[gnu::noinline]] int overflow_the_stack() {
  volatile std::uint8_t frame[4096];
  for (int i = static_cast<int>(sizeof frame) - 1; i >= 0; --i) frame[i] = static_cast<std::uint8_t>(i);
  return frame[0];
}
#endif

volatile std::uint32_t index_source = 7;

}  // namespace

int main() {
  contour::port::write_line("fault probe start");
#if defined(CONTOUR_PROBE_BUS_FAULT)
  // An address no memory answers on the emulated board (probes/CMakeLists.txt): BusFault (133).
  const auto* unmapped = reinterpret_cast<const volatile std::uint32_t*>(CONTOUR_PROBE_UNMAPPED_ADDRESS);
  contour::port::write_hex(*unmapped);
#elif defined(CONTOUR_PROBE_STACK_OVERFLOW)
  contour::port::write_int(overflow_the_stack());
#elif defined(CONTOUR_PROBE_AT_OUT_OF_RANGE)
  // A library "throw" under -fno-exceptions: libstdc++_nano calls abort(), which the
  // port turns into "ABORT" and exit code 134 (port/cortex_m/runtime.cpp).
  std::array<int, 4> values{};
  contour::port::write_int(values.at(index_source));
#endif
  contour::port::write_line("fault probe survived: no fault was raised");
  return 0;
}
