# The lumped-model plant (sim_host/include/contour/sim/plant.hpp, racer3_plant.hpp), float
# and double. The plant obeys the lib/ rules (no heap): NO_HEAP.
contour_add_suite(test_plant NO_HEAP LIBRARIES contour_sim_host TESTS test_plant test_plant.cpp)
# The longest of the sanitizer run (~2 min under ASan): started first (ctest's COST).
set_tests_properties(test_plant PROPERTIES COST 120)
