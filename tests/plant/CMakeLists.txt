# The lumped-model plant (sim_host/include/contour/sim/plant.hpp, racer3_plant.hpp), float
# and double. The plant obeys the lib/ rules (no heap): the suite links the counting
# allocator of tests/support and is built with Eigen's runtime malloc check (under the
# sanitizers only operator new/delete are counted, as in tests/CMakeLists.txt).
contour_add_test(test_plant test_plant.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../support/alloc_counter.cpp)
target_link_libraries(test_plant PRIVATE contour_sim_host)
target_compile_definitions(test_plant PRIVATE EIGEN_RUNTIME_NO_MALLOC
  $<$<BOOL:${CONTOUR_SANITIZE}>:CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY>)
