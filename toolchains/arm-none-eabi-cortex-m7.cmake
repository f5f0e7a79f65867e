# Cortex-M7 (STM32H743 class, run under qemu-system-arm -M mps2-an500):
# arm-none-eabi-gcc, double-precision FPU (fpv5-d16), hard float ABI. Used by the
# cortex-m7 preset, which builds port/ for the board mps2_an500 (its linker script and
# <contour/port/board.hpp>: the images' scalar is double).
set(CMAKE_SYSTEM_PROCESSOR cortex-m7)
set(CONTOUR_PORT_BOARD mps2_an500)
set(CONTOUR_PORT_TARGET cortex-m7)
set(CONTOUR_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16")  # thumb/v7e-m+dp/hard
set(CONTOUR_QEMU_MACHINE mps2-an500)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
