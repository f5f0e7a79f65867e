// Reset and vector table of an ARMv7-M part (the board's interrupt count from
// <contour/port/board.hpp>; the memory map from its linker script). No crt0: the reset
// handler below is the whole C/C++ start-up.
#include "system_control.hpp"

#include <contour/port/board.hpp>
#include <contour/port/semihosting.hpp>

#include <array>
#include <cstdint>

extern "C" {
// Symbols of the board's linker script (stm32f405.ld, mps2_an500.ld).
extern const std::uint32_t __stack_bottom[];
extern const std::uint32_t __stack_top[];
// .data and .bss: the start-up code below writes them.
// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables)
extern std::uint32_t __data_start[];
extern std::uint32_t __data_end[];
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)
extern const std::uint32_t __data_load[];
using InitFunction = void (*)();
extern const InitFunction __preinit_array_start[];
extern const InitFunction __preinit_array_end[];
extern const InitFunction __init_array_start[];
extern const InitFunction __init_array_end[];

void contour_reset_handler();
void contour_fault_entry();  // cortex_m/fault.cpp
void contour_startup();
[[noreturn]] void contour_exit_from_main(int status);
}

namespace {

using Vector = void (*)();
constexpr int system_vector_count = 15;  // exceptions 1..15; slot 0 is the stack pointer
using contour::port::irq_count;

struct VectorTable {
  const void* initial_stack_pointer;
  std::array<Vector, system_vector_count + irq_count> vectors;
};

constexpr std::array<Vector, system_vector_count + irq_count> make_vectors() {
  std::array<Vector, system_vector_count + irq_count> vectors{};
  for (auto& vector : vectors) vector = contour_fault_entry;
  vectors[0] = contour_reset_handler;  // exception 1
  for (int reserved : {7, 8, 9, 10, 13}) vectors[reserved - 1] = nullptr;
  return vectors;
}

// constexpr: the table must be constant data in flash, never a dynamic initialisation.
[[gnu::used, gnu::section(".isr_vector")]] constexpr VectorTable vector_table{__stack_top,
                                                                                  make_vectors()};

void run_all(const InitFunction* first, const InitFunction* last) {
  for (; first != last; ++first) (*first)();
}

}  // namespace

// The FPU must be on before any code the compiler may have given a floating-point instruction,
// so this runs in assembly first: CPACR (0xE000ED88) bits 20-23 grant full access to
// coprocessors 10 and 11. The stack pointer was loaded by the core from vector_table.
extern "C" [[gnu::naked]] void contour_reset_handler() {
  asm volatile(
      "movw r0, #0xED88\n\t"
      "movt r0, #0xE000\n\t"
      "ldr r1, [r0]\n\t"
      "orr r1, r1, #(0xF << 20)\n\t"
      "str r1, [r0]\n\t"
      "dsb\n\t"
      "isb\n\t"
      "bl contour_startup\n\t"
      "bl main\n\t"  // main is called from here: C++ forbids calling it from C++
      "b contour_exit_from_main\n\t");
}

extern "C" void contour_startup() {
  namespace scb = contour::port::scb;
  const std::uint32_t* source = __data_load;
  for (std::uint32_t* word = __data_start; word != __data_end; ++word) *word = *source++;
  for (std::uint32_t* word = __bss_start; word != __bss_end; ++word) *word = 0u;
  // QEMU and the chip boot with flash aliased at 0; a bootloader may not.
  scb::reg(scb::vtor) = reinterpret_cast<std::uintptr_t>(&vector_table);  // NOLINT(cppcoreguidelines-pro-type-reinterpret-cast): VTOR takes an address
  // Report MemManage, BusFault and UsageFault by name instead of as HardFault.
  scb::reg(scb::shcsr) = scb::reg(scb::shcsr) | scb::shcsr_fault_enables;
  // The stack guard: the main stack's lowest 32 bytes (the linker script puts it at the
  // bottom of RAM, 32-byte aligned) become an MPU region without access, so an overflow
  // faults (MemManage) on its first write below the stack, whatever lies below RAM on
  // the board. Region 0; everything else keeps the default memory map (PRIVDEFENA).
  if (((scb::reg(scb::mpu_type) >> 8u) & 0xffu) != 0u) {
    scb::reg(scb::mpu_rnr) = 0u;
    scb::reg(scb::mpu_rbar) = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_bottom));  // NOLINT(cppcoreguidelines-pro-type-reinterpret-cast): RBAR takes an address
    scb::reg(scb::mpu_rasr) = scb::mpu_rasr_xn | scb::mpu_rasr_size_32_bytes | scb::mpu_rasr_enable;
    scb::reg(scb::mpu_ctrl) = scb::mpu_ctrl_enable | scb::mpu_ctrl_privdefena;
  }
  asm volatile("dsb\n\tisb" ::: "memory");
  run_all(__preinit_array_start, __preinit_array_end);
  run_all(__init_array_start, __init_array_end);  // static constructors
}

extern "C" void contour_exit_from_main(int status) { contour::port::semihosting_exit(status); }
