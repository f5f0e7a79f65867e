# Suites of the HAL contract (hal/include/contour/hal/hal.hpp), the joint reference grid
# (lib/include/contour/joint_reference.hpp) and the 5 kHz servo runtime
# (lib/include/contour/servo.hpp), each in float and double. Test names all contain
# "servo", so `ctest -R servo` runs exactly these.
contour_add_test(test_servo_hal test_servo_hal.cpp)
target_link_libraries(test_servo_hal PRIVATE contour::hal)

contour_add_test(test_servo_joint_reference test_servo_joint_reference.cpp)
target_link_libraries(test_servo_joint_reference PRIVATE contour::hal)

# The servo against fake HAL types; also the no-heap checks of start_pass / tick, so it
# links the counting allocator and Eigen's runtime malloc check (as tests/test_no_heap).
contour_add_test(test_servo test_servo.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../support/alloc_counter.cpp)
target_link_libraries(test_servo PRIVATE contour::hal)
target_compile_definitions(test_servo PRIVATE EIGEN_RUNTIME_NO_MALLOC
  $<$<BOOL:${CONTOUR_SANITIZE}>:CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY>)
