# Rigid-body dynamics (lib/include/contour/dynamics.hpp, racer3_dynamics.hpp), float and
# double. The suite also proves that none of it touches the heap (NO_HEAP).
contour_add_suite(test_dynamics NO_HEAP TESTS test_dynamics test_dynamics.cpp)
