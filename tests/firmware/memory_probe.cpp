// Memory budget probe: each build must be refused by the ASSERTs of stm32f405.ld.
#include <cstdint>

namespace {

#if defined(CONTOUR_PROBE_RAM_OVERFLOW)
// 121 KB of .bss + the default 8 KB stack > 128 KB of SRAM.
volatile std::uint8_t too_much_ram[121 * 1024];
#elif defined(CONTOUR_PROBE_FLASH_OVERFLOW)
// 1 MB of constants + vector table and code > 1 MB of flash.
const std::uint8_t too_much_flash[1024 * 1024] = {1};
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
