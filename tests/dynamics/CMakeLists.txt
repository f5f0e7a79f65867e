# Rigid-body dynamics (lib/include/contour/dynamics.hpp, racer3_dynamics.hpp), float and
# double. The suite also proves that none of it touches the heap: it links the counting
# allocator of tests/support and is built with Eigen's runtime malloc check (under the
# sanitizers only operator new/delete are counted, as in tests/CMakeLists.txt).
contour_add_test(test_dynamics test_dynamics.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../support/alloc_counter.cpp)
target_compile_definitions(test_dynamics PRIVATE EIGEN_RUNTIME_NO_MALLOC
  $<$<BOOL:${CONTOUR_SANITIZE}>:CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY>)
