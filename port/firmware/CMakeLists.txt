# Firmware images. Each runs a fixed check, prints through semihosting and exits;
# tests/firmware/ runs them in QEMU from the host build.

# The port itself: start-up, static constructors, FPU, console formatting.
contour_add_firmware(port_smoke SOURCES port_smoke/main.cpp)

# Forward kinematics and Jacobian of the default robot in float, compared on the host.
contour_add_firmware(fk_check SOURCES fk_check/main.cpp)

# Processor-in-the-loop: whole passes of a paper case (servo, lumped plant, score,
# learning) in float, as sim_host's experiment runs them; port/pil/run_pil.sh runs it.
# The task reference and q_d of both cases are generated at build time by a HOST
# program (sim_host/tools/pil_make_tables.cpp, compiled with the host's C++ compiler
# against the same headers; a host tool, so it lives outside port/ and may use the heap)
# into constant tables, which stay in flash.
set(CONTOUR_PIL_GRID_RATE_HZ 500 CACHE STRING "Learning grid of the pil image, Hz (divides 5000)")
# Grid samples the image holds (RAM: 36 bytes each, main.cpp). Case 1 (ellipse) at
# 500 Hz has 2641 samples (lead-in and lead-out included), Case 2 (astroid) 1001.
set(CONTOUR_PIL_CAPACITY 2641 CACHE STRING "Learning samples the pil image holds")
find_program(CONTOUR_HOST_CXX NAMES g++ c++ clang++ REQUIRED)
get_target_property(pil_eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
set(pil_gen ${CMAKE_CURRENT_BINARY_DIR}/pil_generated)
file(GLOB pil_lib_headers ${contour_SOURCE_DIR}/lib/include/contour/*.hpp)
set(pil_host_includes -I${contour_SOURCE_DIR}/lib/include -I${contour_SOURCE_DIR}/hal/include)
foreach(dir IN LISTS pil_eigen_includes)
  list(APPEND pil_host_includes -I${dir})
endforeach()
add_custom_command(
  OUTPUT ${pil_gen}/pil_make_tables
  COMMAND ${CMAKE_COMMAND} -E make_directory ${pil_gen}
  COMMAND ${CONTOUR_HOST_CXX} -std=c++17 -O2 ${pil_host_includes}
          ${contour_SOURCE_DIR}/sim_host/tools/pil_make_tables.cpp -o ${pil_gen}/pil_make_tables
  DEPENDS ${contour_SOURCE_DIR}/sim_host/tools/pil_make_tables.cpp ${pil_lib_headers}
  COMMENT "Building the host table generator of the pil image"
  VERBATIM)
add_custom_command(
  OUTPUT ${pil_gen}/pil_tables.cpp ${pil_gen}/pil_tables_size.hpp
  COMMAND ${pil_gen}/pil_make_tables ${CONTOUR_PIL_GRID_RATE_HZ} ${pil_gen}/pil_tables.cpp
          ${pil_gen}/pil_tables_size.hpp
  DEPENDS ${pil_gen}/pil_make_tables
  COMMENT "Generating the pil reference tables (${CONTOUR_PIL_GRID_RATE_HZ} Hz grid)"
  VERBATIM)
contour_add_firmware(pil
  SOURCES pil/main.cpp ${pil_gen}/pil_tables.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/cmdline.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/number_text.cpp
          ${contour_SOURCE_DIR}/port/cortex_m/systick.cpp
  STACK_SIZE 16384)
target_include_directories(pil PRIVATE pil ${pil_gen} ${contour_SOURCE_DIR}/sim_host/include)
target_compile_definitions(pil PRIVATE CONTOUR_PIL_CAPACITY=${CONTOUR_PIL_CAPACITY})
