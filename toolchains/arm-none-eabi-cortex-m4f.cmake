# Cortex-M4F (STM32F405 class, run under qemu-system-arm -M netduinoplus2):
# arm-none-eabi-gcc, single-precision FPU, hard float ABI. Used by the cortex-m4f preset,
# which builds port/ (startup, linker script, images) for the board stm32f405 (its linker
# script and <contour/port/board.hpp>: the images' scalar is float).
set(CMAKE_SYSTEM_PROCESSOR cortex-m4)
set(CONTOUR_PORT_BOARD stm32f405)
set(CONTOUR_PORT_TARGET cortex-m4f)
set(CONTOUR_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")  # thumb/v7e-m+fp/hard
set(CONTOUR_QEMU_MACHINE netduinoplus2)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
