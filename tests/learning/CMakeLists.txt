# Suites of the learning step (lib/include/contour/{q_filter,learning}.hpp). Test names
# all contain "learning", so `ctest -R learning` runs exactly these.
contour_add_test(test_learning_q_filter test_q_filter.cpp)
contour_add_test(test_learning_ilc test_learning.cpp)
contour_add_test(test_learning_compact test_compact.cpp)

# The update allocates nothing: the counting allocator of tests/support plus Eigen's own
# check (as tests/test_no_heap.cpp).
contour_add_test(test_learning_no_heap test_learning_no_heap.cpp ../support/alloc_counter.cpp)
target_compile_definitions(test_learning_no_heap PRIVATE EIGEN_RUNTIME_NO_MALLOC
  $<$<BOOL:${CONTOUR_SANITIZE}>:CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY>)
contour_add_test(test_learning_errors test_learning_errors.cpp)
