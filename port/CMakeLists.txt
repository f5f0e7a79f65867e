# The Cortex-M4F port (STM32F405 class, run under qemu-system-arm -M netduinoplus2)
# and the firmware images built with it. Only configured by a cross build.

# Start-up, vector table, fault reports, C/C++ runtime hooks and the semihosting
# console. An OBJECT library, so every image links all of these objects (the vector
# table and the runtime hooks must win over newlib's members) and --gc-sections drops
# what an image does not use.
add_library(contour_port_cortex_m4f OBJECT
  cortex_m/console.cpp
  cortex_m/fault.cpp
  cortex_m/runtime.cpp
  cortex_m/semihosting.cpp
  stm32f405/startup.cpp)
add_library(contour::port_cortex_m4f ALIAS contour_port_cortex_m4f)
target_include_directories(contour_port_cortex_m4f PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m/include)
target_link_libraries(contour_port_cortex_m4f PRIVATE contour_build_flags)

include(cmake/contour_firmware.cmake)
set(linker_script ${CMAKE_CURRENT_SOURCE_DIR}/stm32f405/stm32f405.ld)
list(TRANSFORM CONTOUR_FIRMWARE_FORBIDDEN_SYMBOLS PREPEND "-Wl,--wrap=" OUTPUT_VARIABLE wraps)
target_link_options(contour_port_cortex_m4f INTERFACE
  -T${linker_script}
  ${wraps}
  -Wl,--print-memory-usage
  # A link warning (RWX segment, stub syscall, ...) is a defect like a compile warning.
  -Wl,--fatal-warnings)
set_property(TARGET contour_port_cortex_m4f APPEND PROPERTY INTERFACE_LINK_DEPENDS ${linker_script})

add_subdirectory(firmware)
