/* STM32H743 class drive controller (Cortex-M7, double-precision FPU) as emulated by
 * qemu-system-arm -M mps2-an500: the sizes are the H743's, the addresses the emulator's.
 *
 * QEMU's AN500 model (hw/arm/mps2.c; docs/system/arm/mps2.rst) maps ZBT SSRAM1, 4 MB at
 * 0x00000000 (the core fetches its vector table there), ZBT SSRAM 2&3, 4 MB at
 * 0x20000000, and 16 MB of PSRAM at 0x60000000; nothing at 0x08000000 or 0x24000000,
 * where the H743 has its flash and AXI SRAM. So:
 * - FLASH, 2 MB at 0x00000000 (in SSRAM1): the H743's 2 MB of flash (RM0433, 2.3);
 * - RAM, 512 KB at 0x20000000 (in SSRAM 2&3): the H743's AXI SRAM, 512 KB, its largest
 *   single RAM (the D1 domain's, on the M7's 64-bit AXI bus, cached), which holds the
 *   stack and the whole learning state, so that one region bounds what a contour may
 *   use. The part's other RAMs (DTCM 128 KB, SRAM1-3 288 KB, SRAM4 64 KB, backup 4 KB)
 *   are separate regions at other addresses; the images place nothing there, so the
 *   audit counts 512 KB and not the part's 1 MB.
 * Deliberately absent: a heap (no heap section, no `end` symbol; the link rejects
 * _sbrk, port/cmake/contour_firmware.cmake).
 *
 * RAM layout as on the STM32F405:  0x20000000 [ stack | .data | .bss | unused ] 0x20080000
 * On the H743 the stack's overflow below the AXI SRAM would leave every RAM and fault;
 * on the emulator the addresses below 0x20000000 are an unimplemented device (reads 0,
 * writes ignored). On both the stack guard (the stack's lowest 32 bytes, an MPU region
 * without access, cortex_m/startup.cpp) faults first (MemManage).
 */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 2048K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 512K
}

/* Main stack size in bytes; an image sets its own with -Wl,--defsym=__stack_size=N
 * (contour_add_firmware(... STACK_SIZE N)). */
__stack_size = DEFINED(__stack_size) ? __stack_size : 8K;

ENTRY(contour_reset_handler)

SECTIONS
{
  .isr_vector :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)  /* interworking stubs; empty on Thumb-only */
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  /* Unwind tables of library code; with -fno-exceptions nothing reads them. */
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  /* Run by contour_startup (port/cortex_m/startup.cpp) before main. */
  .preinit_array :
  {
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } > FLASH

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT_BY_INIT_PRIORITY(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_bottom = .;
    . += __stack_size;
    __stack_top = .;
  } > RAM

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  __ram_start = ORIGIN(RAM);
  __ram_end = ORIGIN(RAM) + LENGTH(RAM);
  __flash_used = __data_load + SIZEOF(.data) - ORIGIN(FLASH);
  __ram_used = __bss_end - ORIGIN(RAM);
}

/* The region checks of ld catch an overflow too; these say what to do about it. */
ASSERT(__stack_size >= 1K && __stack_size % 8 == 0,
       "mps2_an500.ld: __stack_size must be at least 1 KB and a multiple of 8 (AAPCS)")
ASSERT(__stack_bottom % 32 == 0,
       "mps2_an500.ld: the stack's bottom must be 32-byte aligned (the MPU's stack guard, cortex_m/startup.cpp)")
ASSERT(__stack_bottom == ORIGIN(RAM),
       "mps2_an500.ld: the stack must start at the bottom of RAM, below .data and .bss")
ASSERT(__stack_size + SIZEOF(.data) + SIZEOF(.bss) <= LENGTH(RAM),
       "mps2_an500.ld: stack + .data + .bss do not fit in the 512 KB of AXI SRAM")
ASSERT(__flash_used <= LENGTH(FLASH),
       "mps2_an500.ld: code + constants + .data image do not fit in the 2 MB of flash")
