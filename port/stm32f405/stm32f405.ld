/* STM32F405 as emulated by qemu-system-arm -M netduinoplus2: 1 MB flash, 128 KB SRAM.
 *
 * Deliberately absent:
 * - the 64 KB CCM RAM at 0x10000000: QEMU 7.2 does not map it, so anything placed
 *   there would fault in every check;
 * - a heap: there is no heap section and no `end` symbol, so even a stray _sbrk would
 *   find no memory to hand out (and the link rejects _sbrk anyway, see
 *   port/cmake/contour_firmware.cmake).
 *
 * RAM layout, modm style:  0x20000000 [ stack | .data | .bss | unused ] 0x20020000
 * The stack grows down toward 0x20000000: an overflow meets the stack guard first (its
 * lowest 32 bytes, an MPU region without access, cortex_m/startup.cpp) and faults
 * (MemManage) instead of silently overwriting .data or .bss; below it, RAM ends.
 */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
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
       "stm32f405.ld: __stack_size must be at least 1 KB and a multiple of 8 (AAPCS)")
ASSERT(__stack_bottom % 32 == 0,
       "stm32f405.ld: the stack's bottom must be 32-byte aligned (the MPU's stack guard, cortex_m/startup.cpp)")
ASSERT(__stack_bottom == ORIGIN(RAM),
       "stm32f405.ld: the stack must start at the bottom of RAM, below .data and .bss")
ASSERT(__stack_size + SIZEOF(.data) + SIZEOF(.bss) <= LENGTH(RAM),
       "stm32f405.ld: stack + .data + .bss do not fit in the 128 KB of SRAM")
ASSERT(__flash_used <= LENGTH(FLASH),
       "stm32f405.ld: code + constants + .data image do not fit in the 1 MB of flash")
