// Memory budget probe: each build must be refused by the ASSERTs of the board's linker
// script (stm32f405.ld: 128 KB SRAM, 1 MB flash; mps2_an500.ld: 512 KB, 2 MB), whose
// sizes probes/CMakeLists.txt passes as CONTOUR_PROBE_RAM_KB and CONTOUR_PROBE_FLASH_KB.
#include <cstdint>

namespace {

#if defined(CONTOUR_PROBE_RAM_OVERFLOW)
// RAM - 7 KB of .bss + the default 8 KB stack > RAM.
volatile std::uint8_t too_much_ram[(CONTOUR_PROBE_RAM_KB - 7) * 1024];
#elif defined(CONTOUR_PROBE_FLASH_OVERFLOW)
// All of the flash in constants + vector table and code > the flash.
const std::uint8_t too_much_flash[CONTOUR_PROBE_FLASH_KB * 1024] = {1};
volatile std::uint32_t index_source = 0;  // the array cannot be folded away
#endif

}  // namespace

int main() {
#if defined(CONTOUR_PROBE_RAM_OVERFLOW)
  too_much_ram[0] = 1;
  return too_much_ram[sizeof too_much_ram - 1];
#elif defined(CONTOUR_PROBE_FLASH_OVERFLOW)
  return too_much_flash[index_source];
#else
  return 0;
#endif
}
