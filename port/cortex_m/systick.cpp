#include <contour/port/board.hpp>
#include <contour/port/systick.hpp>

#include <array>
#include <cstdint>

extern "C" {
extern const std::uint32_t __stack_top[];
void contour_reset_handler();
void contour_fault_entry();
void contour_systick_handler();
}

namespace contour::port {
namespace {

volatile std::uint32_t& reg(std::uintptr_t address) {
  // A memory-mapped register at a fixed address: the one way to name it.
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast,performance-no-int-to-ptr)
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

constexpr std::uintptr_t syst_csr = 0xE000E010;
constexpr std::uintptr_t syst_rvr = 0xE000E014;
constexpr std::uintptr_t syst_cvr = 0xE000E018;
constexpr std::uintptr_t vtor = 0xE000ED08;
constexpr std::uint32_t reload = 0x00FFFFFFu;

// Written by the SysTick handler, read by systick_now(): shared with an interrupt.
volatile std::uint32_t wraps = 0;  // NOLINT(cppcoreguidelines-avoid-non-const-global-variables)

using Vector = void (*)();
constexpr int vector_count = 15 + irq_count;  // as cortex_m/startup.cpp

struct VectorTable {
  const void* initial_stack_pointer;
  std::array<Vector, vector_count> vectors;
};

constexpr std::array<Vector, vector_count> make_vectors() {
  std::array<Vector, vector_count> v{};
  for (auto& entry : v) entry = contour_fault_entry;
  v[0] = contour_reset_handler;
  for (int reserved : {7, 8, 9, 10, 13}) v[reserved - 1] = nullptr;
  v[15 - 1] = contour_systick_handler;  // exception 15
  return v;
}

// At most 97 words + SP: VTOR needs the next power of two (512 bytes) as alignment.
alignas(512) constexpr VectorTable table{__stack_top, make_vectors()};

}  // namespace

void systick_start() {
  reg(syst_csr) = 0u;
  wraps = 0u;
  reg(vtor) = reinterpret_cast<std::uintptr_t>(&table);  // NOLINT(cppcoreguidelines-pro-type-reinterpret-cast): VTOR takes an address
  asm volatile("dsb\n\tisb" ::: "memory");
  reg(syst_rvr) = reload;
  reg(syst_cvr) = 0u;
  reg(syst_csr) = 0x7u;  // ENABLE | TICKINT | CLKSOURCE = processor clock
  asm volatile("cpsie i" ::: "memory");
}

std::uint64_t systick_now() {
  // A wrap between the two reads of `wraps` means the counter value may belong to
  // either side: read again.
  for (;;) {
    const std::uint32_t before = wraps;
    const std::uint32_t value = reg(syst_cvr);
    const std::uint32_t after = wraps;
    if (before == after) {
      return static_cast<std::uint64_t>(before) * (static_cast<std::uint64_t>(reload) + 1u) +
             static_cast<std::uint64_t>(reload - value);
    }
  }
}

}  // namespace contour::port

extern "C" void contour_systick_handler() { contour::port::wraps = contour::port::wraps + 1u; }
