// The few ARMv7-M System Control Block registers the port touches (ARMv7-M ARM, B3.2).
// Private to the port: nothing above port/ should reach for core registers.
#pragma once

#include <cstdint>

namespace contour::port::scb {

inline volatile std::uint32_t& reg(std::uintptr_t address) {
  // A memory-mapped register at a fixed address: the one way to name it.
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast,performance-no-int-to-ptr)
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

constexpr std::uintptr_t vtor = 0xE000ED08;   // vector table offset
constexpr std::uintptr_t shcsr = 0xE000ED24;  // system handler control and state
constexpr std::uintptr_t cfsr = 0xE000ED28;   // configurable fault status (MMFSR|BFSR|UFSR)
constexpr std::uintptr_t hfsr = 0xE000ED2C;   // hard fault status
constexpr std::uintptr_t mmfar = 0xE000ED34;  // memory manage fault address
constexpr std::uintptr_t bfar = 0xE000ED38;   // bus fault address
// CPACR (0xE000ED88) is written by the reset handler in assembly, before any C++ runs.

// The MPU (ARMv7-M PMSAv7, B3.5): region number, base, attributes and size; control.
constexpr std::uintptr_t mpu_type = 0xE000ED90;
constexpr std::uintptr_t mpu_ctrl = 0xE000ED94;
constexpr std::uintptr_t mpu_rnr = 0xE000ED98;
constexpr std::uintptr_t mpu_rbar = 0xE000ED9C;
constexpr std::uintptr_t mpu_rasr = 0xE000EDA0;
// The stack guard: the lowest 32 bytes of the main stack, no access, never executed.
constexpr std::uint32_t stack_guard_bytes = 32;
constexpr std::uint32_t mpu_rasr_xn = 1u << 28;             // no instruction fetch
constexpr std::uint32_t mpu_rasr_size_32_bytes = 4u << 1;   // SIZE = log2(32) - 1
constexpr std::uint32_t mpu_rasr_enable = 1u;               // AP = 000: no access at all
constexpr std::uint32_t mpu_ctrl_enable = 1u;
constexpr std::uint32_t mpu_ctrl_privdefena = 1u << 2;      // the default map elsewhere

// SHCSR enable bits of the MemManage, BusFault and UsageFault handlers.
constexpr std::uint32_t shcsr_fault_enables = (1u << 16) | (1u << 17) | (1u << 18);

}  // namespace contour::port::scb
