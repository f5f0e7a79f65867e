# Probe images that must NOT link, or must fault, built by a throw-away cross
# configure that tests/firmware/CMakeLists.txt makes from the host build. It adds the
# real project, so the probes are built with exactly the toolchain, port and
# contour_add_firmware() of the target's preset (cortex-m4f or cortex-m7).
cmake_minimum_required(VERSION 3.22)
project(contour_firmware_probes LANGUAGES CXX)

set(CONTOUR_SOURCE_DIR "" CACHE PATH "Root of the contour source tree")
if(NOT CMAKE_CROSSCOMPILING OR NOT EXISTS ${CONTOUR_SOURCE_DIR}/port/CMakeLists.txt)
  message(FATAL_ERROR "configure with a toolchain of toolchains/ (cortex-m4f, cortex-m7) and -DCONTOUR_SOURCE_DIR=<root>")
endif()
add_subdirectory(${CONTOUR_SOURCE_DIR} contour)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# One source for every link probe: the control defines nothing and must link; each
# other probe adds exactly one forbidden use (see link_probe.cpp).
foreach(probe control malloc new virtual_destructor throw printf)
  contour_add_firmware(link_probe_${probe} SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../link_probe.cpp)
  string(TOUPPER ${probe} define)
  target_compile_definitions(link_probe_${probe} PRIVATE CONTOUR_PROBE_${define})
endforeach()
target_compile_options(link_probe_throw PRIVATE -fexceptions)

# Memory budget probes: the linker script's ASSERTs must refuse them. The board's sizes:
if(CONTOUR_PORT_BOARD STREQUAL "mps2_an500")
  set(ram_kb 512)
  set(flash_kb 2048)
else()
  set(ram_kb 128)
  set(flash_kb 1024)
endif()
foreach(probe ram_overflow flash_overflow)
  contour_add_firmware(memory_probe_${probe} SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../memory_probe.cpp)
  string(TOUPPER ${probe} define)
  target_compile_definitions(memory_probe_${probe} PRIVATE CONTOUR_PROBE_${define}
    CONTOUR_PROBE_RAM_KB=${ram_kb} CONTOUR_PROBE_FLASH_KB=${flash_kb})
endforeach()

# Fault probes: they link, and must end in QEMU with the fault's report and exit code.
# The bus fault reads an address no memory answers on the emulated board: the STM32F405's
# CCM RAM, which QEMU 7.2 does not map; on mps2-an500 the gap between its PSRAM (ends
# 0x60ffffff) and its Ethernet (0xa0000000), hw/arm/mps2.c.
if(CONTOUR_PORT_BOARD STREQUAL "mps2_an500")
  set(unmapped_address 0x70000000u)
else()
  set(unmapped_address 0x10000000u)
endif()
contour_add_firmware(fault_probe_bus_fault SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../fault_probe.cpp)
target_compile_definitions(fault_probe_bus_fault PRIVATE CONTOUR_PROBE_BUS_FAULT
  CONTOUR_PROBE_UNMAPPED_ADDRESS=${unmapped_address})
contour_add_firmware(fault_probe_stack_overflow STACK_SIZE 2048
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../fault_probe.cpp)
target_compile_definitions(fault_probe_stack_overflow PRIVATE CONTOUR_PROBE_STACK_OVERFLOW)
contour_add_firmware(fault_probe_at_out_of_range SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../fault_probe.cpp)
target_compile_definitions(fault_probe_at_out_of_range PRIVATE CONTOUR_PROBE_AT_OUT_OF_RANGE)
