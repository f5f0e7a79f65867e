# Host-side tools: they use the same lib/ code as the firmware, with the host's
# standard library for I/O. The heap is allowed here, not in lib/, hal/ or port/.
add_library(contour_sim_host INTERFACE)
target_include_directories(contour_sim_host INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(contour_sim_host INTERFACE contour::contour)

add_executable(contour_kin src/kin_main.cpp)
target_link_libraries(contour_kin PRIVATE contour_sim_host contour_build_flags)

add_executable(contour_bench src/bench_main.cpp)
target_link_libraries(contour_bench PRIVATE contour_sim_host contour_build_flags)

add_executable(contour_demo src/demo_main.cpp)
target_link_libraries(contour_demo PRIVATE contour_sim_host contour_build_flags)

add_executable(contour_sim src/sim_main.cpp)
target_link_libraries(contour_sim PRIVATE contour_sim_host contour_build_flags)
