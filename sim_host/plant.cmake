# The lumped-model plant (include/contour/sim/plant.hpp, racer3_plant.hpp,
# racer3_setup.hpp): heap-free like lib/, so one target serves the host tools and the
# pil image, which runs the same plant on the target. Included by the top-level
# CMakeLists.txt in the host and the cross build alike.
add_library(contour_sim_plant INTERFACE)
add_library(contour::sim_plant ALIAS contour_sim_plant)
target_include_directories(contour_sim_plant INTERFACE ${CMAKE_CURRENT_LIST_DIR}/include)
target_link_libraries(contour_sim_plant INTERFACE contour::contour)
