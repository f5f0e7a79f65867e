# The Cortex-M port and the firmware images built with it, for the board the toolchain
# names (CONTOUR_PORT_BOARD): stm32f405 (Cortex-M4F, float; qemu-system-arm -M
# netduinoplus2) or mps2_an500 (Cortex-M7, double; -M mps2-an500, standing for an
# STM32H743). A board is a linker script and <contour/port/board.hpp> (the images'
# scalar, the interrupt count). Only configured by a cross build.
if(NOT CONTOUR_PORT_BOARD)
  set(CONTOUR_PORT_BOARD stm32f405)
  set(CONTOUR_PORT_TARGET cortex-m4f)
endif()
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${CONTOUR_PORT_BOARD}/${CONTOUR_PORT_BOARD}.ld)
  message(FATAL_ERROR "port: no board ${CONTOUR_PORT_BOARD} (CONTOUR_PORT_BOARD): stm32f405 or mps2_an500")
endif()

# Start-up, vector table, fault reports, C/C++ runtime hooks and the semihosting
# console. An OBJECT library, so every image links all of these objects (the vector
# table and the runtime hooks must win over newlib's members) and --gc-sections drops
# what an image does not use.
add_library(contour_port OBJECT
  cortex_m/console.cpp
  cortex_m/fault.cpp
  cortex_m/runtime.cpp
  cortex_m/semihosting.cpp
  cortex_m/startup.cpp)
add_library(contour::port ALIAS contour_port)
target_include_directories(contour_port PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m/include
  ${CMAKE_CURRENT_SOURCE_DIR}/${CONTOUR_PORT_BOARD}/include)
target_link_libraries(contour_port PRIVATE contour_build_flags)

include(cmake/contour_firmware.cmake)
set(linker_script ${CMAKE_CURRENT_SOURCE_DIR}/${CONTOUR_PORT_BOARD}/${CONTOUR_PORT_BOARD}.ld)
list(TRANSFORM CONTOUR_FIRMWARE_FORBIDDEN_SYMBOLS PREPEND "-Wl,--wrap=" OUTPUT_VARIABLE wraps)
target_link_options(contour_port INTERFACE
  -T${linker_script}
  ${wraps}
  -Wl,--print-memory-usage
  # A link warning (RWX segment, stub syscall, ...) is a defect like a compile warning.
  -Wl,--fatal-warnings)
set_property(TARGET contour_port APPEND PROPERTY INTERFACE_LINK_DEPENDS ${linker_script})

add_subdirectory(firmware)
