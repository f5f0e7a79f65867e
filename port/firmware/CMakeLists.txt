# Firmware images. Each runs a fixed check, prints through semihosting and exits;
# tests/firmware/ runs them in QEMU from the host build. Each image computes in the
# board's scalar, contour::port::Real (<contour/port/board.hpp>): float on the
# Cortex-M4F, double on the Cortex-M7. The Cortex-M7 build has port_smoke, fk_check and
# pil; the images of a contour received at run time (feasibility_check, contour_load,
# pil_load) are the Cortex-M4F's.

# The port itself: start-up, static constructors, FPU, console formatting.
contour_add_firmware(port_smoke SOURCES port_smoke/main.cpp)

# Forward kinematics and Jacobian of the default robot in Real, compared on the host.
contour_add_firmware(fk_check SOURCES fk_check/main.cpp)

# Processor-in-the-loop: whole passes of a paper case (servo, lumped plant, score,
# learning) in Real, as sim_host's experiment runs them; port/pil/run_pil.sh runs it.
# The task reference and q_d of both cases are generated at build time by a HOST
# program (sim_host/tools/pil_make_tables.cpp, compiled with the host's C++ compiler
# against the same headers; a host tool, so it lives outside port/ and may use the heap)
# into constant tables, which stay in flash.
# The grid and the capacity: Case 1 (ellipse) has 2641 samples at 500 Hz (lead-in and
# lead-out included), 5281 at 1 kHz; Case 2 (astroid) 1001 and 2001. The Cortex-M4F
# learns at 500 Hz in float (RAM: 36 bytes a sample, main.cpp), the Cortex-M7 at 1 kHz
# in double (60 bytes a sample, in its 512 KB).
if(CONTOUR_PORT_TARGET STREQUAL "cortex-m7")
  set(pil_rate 1000)
  set(pil_capacity 5281)
  set(pil_precision double)
else()
  set(pil_rate 500)
  set(pil_capacity 2641)
  set(pil_precision float)
endif()
set(CONTOUR_PIL_GRID_RATE_HZ ${pil_rate} CACHE STRING "Learning grid of the pil image, Hz (divides 5000)")
set(CONTOUR_PIL_CAPACITY ${pil_capacity} CACHE STRING "Learning samples the pil image holds")
find_program(CONTOUR_HOST_CXX NAMES g++ c++ clang++ REQUIRED)
set(pil_gen ${CMAKE_CURRENT_BINARY_DIR}/pil_generated)
# The generator: sim_host/tools as a host project of its own (the host's compiler, the
# project's warnings as errors), rebuilt when its sources or the library change.
include(ExternalProject)
set(pil_tool_dir ${CMAKE_CURRENT_BINARY_DIR}/pil_make_tables)
ExternalProject_Add(pil_make_tables
  SOURCE_DIR ${contour_SOURCE_DIR}/sim_host/tools
  BINARY_DIR ${pil_tool_dir}
  CMAKE_ARGS -DCMAKE_CXX_COMPILER=${CONTOUR_HOST_CXX} -DCMAKE_BUILD_TYPE=Release
             -DCONTOUR_WARNINGS_AS_ERRORS=${CONTOUR_WARNINGS_AS_ERRORS}
  # Where the cross build found Eigen (a list passes whole as a cache entry).
  CMAKE_CACHE_ARGS -DEigen3_DIR:PATH=${Eigen3_DIR} -DCMAKE_PREFIX_PATH:STRING=${CMAKE_PREFIX_PATH}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${pil_tool_dir}/pil_make_tables)
add_custom_command(
  OUTPUT ${pil_gen}/pil_tables.cpp ${pil_gen}/pil_tables_size.hpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${pil_gen}
  COMMAND ${pil_tool_dir}/pil_make_tables ${CONTOUR_PIL_GRID_RATE_HZ} ${pil_gen}/pil_tables.cpp
          ${pil_gen}/pil_tables_size.hpp ${pil_precision}
  DEPENDS pil_make_tables ${pil_tool_dir}/pil_make_tables
  COMMENT "Generating the pil reference tables (${CONTOUR_PIL_GRID_RATE_HZ} Hz grid, ${pil_precision})"
  VERBATIM)
# The tables as a target of their own: what a copy of the image (the audit's capacity
# probes) needs before it compiles, without the image itself.
add_custom_target(pil_tables DEPENDS ${pil_gen}/pil_tables.cpp ${pil_gen}/pil_tables_size.hpp)
contour_add_firmware(pil
  SOURCES pil/main.cpp ${pil_gen}/pil_tables.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/cmdline.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/number_text.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/systick.cpp
  LIBRARIES contour::sim_plant
  STACK_SIZE 16384)
# The case source (pil/flash/pil_case_source.hpp): the generated tables, made first by
# their own target (one rule for the two targets that use them).
add_dependencies(pil pil_tables)
target_include_directories(pil PRIVATE pil/flash pil ${pil_gen} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pil PRIVATE CONTOUR_PIL_CAPACITY=${CONTOUR_PIL_CAPACITY})

if(NOT CONTOUR_PORT_TARGET STREQUAL "cortex-m4f")
  return()
endif()

# The feasibility check of a joint reference in float, one case per check, compared on
# the host.
contour_add_firmware(feasibility_check SOURCES feasibility_check/main.cpp)
target_include_directories(feasibility_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# A contour received at run time (a CSV file over semihosting): checked by the library's
# reader, its joint reference by inverse kinematics and the feasibility check, in float;
# compared with the host in tests/firmware. RAM a sample: the float task reference (40)
# with its share of the block search bounds, and q_d (24); ./run audit measures it.
set(CONTOUR_LOAD_CAPACITY 1024 CACHE STRING "Samples of a contour the contour_load image holds")
contour_add_firmware(contour_load
  SOURCES contour_load/main.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/cmdline.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/semihosting_file.cpp
  LIBRARIES contour::sim_plant)
target_include_directories(contour_load PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(contour_load PRIVATE CONTOUR_LOAD_CAPACITY=${CONTOUR_LOAD_CAPACITY})

# The same passes on a contour received at run time: pil/main.cpp with the case source
# pil/file/pil_case_source.hpp, which reads a CSV file over semihosting, checks it, and
# builds the task reference in RAM on the target (in codes), its q_d by IK into the
# learning state. RAM a sample: the reference beside the pil's S and log (./run audit
# measures it, and the longest contour that fits); the stack reserved is
# the pil's worst-case bound with the reader's and the inverse kinematics' frames and a
# margin (the audit checks it).
include(${CMAKE_CURRENT_SOURCE_DIR}/pil_load_capacity.cmake)
set(CONTOUR_PIL_LOAD_CAPACITY ${contour_pil_load_capacity_default} CACHE STRING
    "Samples of a run-time contour the pil_load image learns")
set(CONTOUR_PIL_LOAD_TURNING ${contour_pil_load_turning_default} CACHE STRING
    "Of the pil_load image's capacity, the samples whose orientation may vary (their rotation codes, 6 B each)")
contour_add_firmware(pil_load
  SOURCES pil/main.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/cmdline.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/number_text.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/systick.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/semihosting_file.cpp
  LIBRARIES contour::sim_plant
  STACK_SIZE 10240)
target_include_directories(pil_load PRIVATE pil/file pil ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pil_load PRIVATE CONTOUR_PIL_CAPACITY=${CONTOUR_PIL_LOAD_CAPACITY}
                                            CONTOUR_PIL_LOAD_TURNING=${CONTOUR_PIL_LOAD_TURNING})
