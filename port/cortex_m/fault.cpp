// Every exception except reset ends the program: the checks run no interrupts, so any
// exception is a bug. It is reported on the console and the exit code is
// 128 + exception number (131 HardFault, 133 BusFault, ...), as a shell reports signals.
#include "system_control.hpp"

#include <contour/port/console.hpp>
#include <contour/port/semihosting.hpp>

#include <cstdint>

extern "C" {
// RAM bounds from the linker script: a stacked frame outside them cannot be read.
extern const std::uint32_t __ram_start[];
extern const std::uint32_t __ram_end[];

// The fault report runs on its own stack: after a stack overflow the main stack
// pointer is below RAM and every push would fault again (lockup).
// NOLINTNEXTLINE(cppcoreguidelines-avoid-non-const-global-variables): written by the fault path
alignas(8) std::uint8_t contour_fault_stack[512];

void contour_fault_entry();
[[noreturn]] void contour_fault_report(const std::uint32_t* frame);
}

namespace {

const char* exception_name(std::uint32_t number) {
  switch (number) {
    case 2: return "NMI";
    case 3: return "HardFault";
    case 4: return "MemManage";
    case 5: return "BusFault";
    case 6: return "UsageFault";
    case 11: return "SVCall";
    case 12: return "DebugMonitor";
    case 14: return "PendSV";
    case 15: return "SysTick";
    default: return number >= 16 ? "IRQ" : "reserved exception";
  }
}

bool frame_readable(const std::uint32_t* frame) {
  constexpr int basic_frame_words = 8;  // r0-r3, r12, lr, pc, xpsr
  // Addresses compared as integers: the frame pointer may point anywhere after a fault.
  // NOLINTBEGIN(cppcoreguidelines-pro-type-reinterpret-cast)
  const auto address = reinterpret_cast<std::uintptr_t>(frame);
  // The stack guard (the lowest bytes of RAM, startup.cpp) cannot be read either.
  return address % 4u == 0u &&
         address >= reinterpret_cast<std::uintptr_t>(__ram_start) + contour::port::scb::stack_guard_bytes &&
         address + basic_frame_words * 4u <= reinterpret_cast<std::uintptr_t>(__ram_end);
  // NOLINTEND(cppcoreguidelines-pro-type-reinterpret-cast)
}

void write_field(const char* label, std::uint32_t value) {
  contour::port::write(label);
  contour::port::write_hex(value);
}

}  // namespace

// Picks the stack the exception frame went to (EXC_RETURN bit 2), switches to the
// fault stack, and reports. Naked: no prologue may push onto a broken stack.
extern "C" [[gnu::naked]] void contour_fault_entry() {
  asm volatile(
      "tst lr, #4\n\t"
      "ite eq\n\t"
      "mrseq r0, msp\n\t"
      "mrsne r0, psp\n\t"
      "movw r1, #:lower16:contour_fault_stack + 512\n\t"
      "movt r1, #:upper16:contour_fault_stack + 512\n\t"
      "msr msp, r1\n\t"
      "b contour_fault_report\n\t");
}

extern "C" [[noreturn, gnu::used]] void contour_fault_report(const std::uint32_t* frame) {
  namespace scb = contour::port::scb;
  std::uint32_t ipsr = 0;
  asm volatile("mrs %0, ipsr" : "=r"(ipsr));
  const std::uint32_t exception = ipsr & 0x1ffu;

  contour::port::write("FAULT ");
  contour::port::write(exception_name(exception));
  if (exception >= 16u) contour::port::write_int(static_cast<std::int32_t>(exception - 16u));
  write_field(" cfsr=", scb::reg(scb::cfsr));
  write_field(" hfsr=", scb::reg(scb::hfsr));
  write_field(" mmfar=", scb::reg(scb::mmfar));
  write_field(" bfar=", scb::reg(scb::bfar));
  if (frame_readable(frame)) {
    write_field(" pc=", frame[6]);
    write_field(" lr=", frame[5]);
  } else {
    write_field(" sp=", reinterpret_cast<std::uintptr_t>(frame));  // NOLINT(cppcoreguidelines-pro-type-reinterpret-cast): the address is the report
    contour::port::write(" (stack frame outside RAM: stack overflow?)");
  }
  contour::port::write("\n");
  contour::port::semihosting_exit(128 + static_cast<int>(exception));
}
