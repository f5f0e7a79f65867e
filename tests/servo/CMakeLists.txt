# The HAL contract (hal/include/contour/hal/hal.hpp), the joint reference grid
# (lib/include/contour/joint_reference.hpp) and the 5 kHz servo runtime
# (lib/include/contour/servo.hpp), each in float and double, with the no-heap checks of
# start_pass / tick (NO_HEAP). The test names all contain "servo": `ctest -R servo`.
contour_add_suite(test_servo_suite NO_HEAP LIBRARIES contour::hal TESTS
  test_servo_hal test_servo_hal.cpp
  test_servo_joint_reference test_servo_joint_reference.cpp
  test_servo test_servo.cpp)
