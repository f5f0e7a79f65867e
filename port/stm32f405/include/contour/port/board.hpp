// The part the Cortex-M4F port stands for: an STM32F405 class drive controller
// (single-precision FPU), run under qemu-system-arm -M netduinoplus2. The images'
// library code is instantiated with Real; the start-up's vector table has irq_count
// interrupt slots. The memory map is the linker script's (stm32f405.ld).
#pragma once

namespace contour::port {

using Real = float;                                   // fpv4-sp-d16: float in hardware
inline constexpr const char* target_name = "cortex-m4f";
inline constexpr const char* precision_name = "float";
inline constexpr const char* emulator_machine = "netduinoplus2";  // qemu-system-arm -M
inline constexpr int irq_count = 82;                  // RM0090, table 61: IRQ 0..81

}  // namespace contour::port
