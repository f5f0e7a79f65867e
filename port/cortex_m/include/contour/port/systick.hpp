// A free-running 64-bit count of SysTick (the core clock, ARMv7-M B3.3) for cost
// measurements. Under QEMU with -icount shift=0 the count is deterministic.
//
// systick_start() installs a vector table of its own (in flash: the port's table with
// the SysTick exception routed to a wrap counter) through VTOR, and starts SysTick with
// the processor clock and the largest reload (2^24 counts between wraps).
#pragma once

#include <cstdint>

namespace contour::port {

void systick_start();
// Counts since systick_start(); monotonic as long as interrupts are enabled.
[[nodiscard]] std::uint64_t systick_now();

}  // namespace contour::port
