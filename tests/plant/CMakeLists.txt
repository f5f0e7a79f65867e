# The lumped-model plant (sim_host/include/contour/sim/plant.hpp, racer3_plant.hpp), float
# and double. The plant obeys the lib/ rules (no heap): NO_HEAP.
# test_plant (unit, also under the sanitizers): every case but the suite "long", whose
# cases simulate seconds of the plant (energy, statics, the noise's statistics; ~3 min
# under ASan, 5 s at -O2): test_plant_long, label sim, the host build only.
contour_add_suite(test_plant NO_HEAP LIBRARIES contour_sim_host TESTS test_plant test_plant.cpp
  ARGS --test-suite-exclude=long)
if(NOT CONTOUR_SANITIZE)
  add_test(NAME test_plant_long COMMAND test_plant --source-file=*/test_plant.cpp --test-suite=long)
  set_tests_properties(test_plant_long PROPERTIES LABELS sim FAIL_REGULAR_EXPRESSION "test cases: +0 [|]")
endif()
