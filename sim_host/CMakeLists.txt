# Host-side tools: they use the same lib/ code as the firmware, with the host's
# standard library for I/O. The heap is allowed here, not in lib/, hal/ or port/.
# The plant's target (plant.cmake) carries this folder's include path.
add_library(contour_sim_host INTERFACE)
target_link_libraries(contour_sim_host INTERFACE contour::sim_plant)

# The tools and the experiment runner are the host build's; the sanitizer build (preset
# host-asan) only needs the headers above.
if(CONTOUR_SANITIZE)
  return()
endif()

# The experiment runner (contour/sim/experiment.hpp), compiled once: its six
# scalar/log combinations in three units that build in parallel.
add_library(contour_experiment STATIC src/experiment_double.cpp src/experiment_float.cpp src/experiment_compact.cpp)
target_link_libraries(contour_experiment PUBLIC contour_sim_host PRIVATE contour_build_flags)

# contour_kin and contour_bench serve `./run kin` and `./run bench`, which build them
# by name (preset host-release); no test runs them, so the test build leaves them out.
add_executable(contour_kin EXCLUDE_FROM_ALL src/kin_main.cpp)
target_link_libraries(contour_kin PRIVATE contour_sim_host contour_build_flags)

add_executable(contour_bench EXCLUDE_FROM_ALL src/bench_main.cpp)
target_link_libraries(contour_bench PRIVATE contour_sim_host contour_build_flags)

add_executable(contour_demo src/demo_main.cpp)
target_link_libraries(contour_demo PRIVATE contour_experiment contour_build_flags)

add_executable(contour_sim src/sim_main.cpp)
target_link_libraries(contour_sim PRIVATE contour_experiment contour_build_flags)

add_executable(contour_analyze src/analyze_main.cpp)
target_link_libraries(contour_analyze PRIVATE contour_sim_host contour_build_flags)
# Dynamic-size Eigen trips GCC 12's -Wnull-dereference inside Eigen's packet loads.
# (A source property: it comes after the warning flags on the command line.)
set_property(SOURCE src/analyze_main.cpp APPEND PROPERTY COMPILE_OPTIONS
  $<$<CXX_COMPILER_ID:GNU>:-Wno-null-dereference> $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overread>)
