# The learning step (lib/include/contour/{q_filter,learning,compact_log}.hpp); the update
# allocates nothing (NO_HEAP: the counting allocator plus Eigen's own check). The test
# names all contain "learning": `ctest -R learning`.
contour_add_suite(test_learning_suite NO_HEAP TESTS
  test_learning_q_filter test_q_filter.cpp
  test_learning_ilc test_learning.cpp
  test_learning_compact test_compact.cpp
  test_learning_no_heap test_learning_no_heap.cpp
  test_learning_errors test_learning_errors.cpp
  test_learning_desired_joints test_desired_joints.cpp
  test_learning_joint_samples test_joint_samples.cpp)
