// The part the Cortex-M7 port stands for: an STM32H743 class drive controller
// (double-precision FPU), run under qemu-system-arm -M mps2-an500 (Arm MPS2 with the
// AN500 FPGA image, a Cortex-M7). The images' library code is instantiated with Real;
// the start-up's vector table has irq_count interrupt slots (QEMU's AN500 model wires
// 32 external interrupts, hw/arm/mps2.c). The memory map is the linker script's
// (mps2_an500.ld).
#pragma once

namespace contour::port {

using Real = double;                                  // fpv5-d16: double in hardware
inline constexpr const char* target_name = "cortex-m7";
inline constexpr const char* precision_name = "double";
inline constexpr const char* emulator_machine = "mps2-an500";  // qemu-system-arm -M
inline constexpr int irq_count = 32;

}  // namespace contour::port
