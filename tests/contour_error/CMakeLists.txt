# The contouring error estimators (lib/include/contour/contour_error.hpp).
contour_add_suite(test_contour_error TESTS test_contour_error test_contour_error.cpp)
