# The fault campaign: each fault injected mid-pass into the servo running the plant, with
# its expected safe outcome; prints the campaign table. A few short passes: label unit,
# so the sanitizers see the fault paths of servo, plant and learning together.
contour_add_suite(test_fault_campaign LIBRARIES contour_sim_host TESTS
  test_fault_campaign test_fault_campaign.cpp)
set_tests_properties(test_fault_campaign PROPERTIES COST 60)

# The experiment runner (sim_host/include/contour/sim/experiment.hpp): its errors, the
# calibration of the PID-only plant against the paper's C1 figures, and the independence
# of the figures from the learning grid (label sim: the host build only).
contour_add_suite(test_sim_runner LABEL sim LIBRARIES contour_experiment TESTS
  test_sim_runner test_sim_runner.cpp)

# The learning claims over 10 and 30 passes (claims_support.hpp): convergence without
# noise, the controllers' order with it, and three contours of other shapes read from
# CSV. Label sim; one ctest per file, so they run in parallel.
contour_add_suite(test_learning_claims LABEL sim LIBRARIES contour_experiment TESTS
  test_convergence test_convergence.cpp
  test_ordering_case1 test_ordering_case1.cpp
  test_ordering_case2 test_ordering_case2.cpp
  test_csv_contours test_csv_contours.cpp)
if(TARGET test_learning_claims)
  # Seconds on 2 cores: ctest starts the costliest first (a fresh build has no timings).
  set_tests_properties(test_ordering_case1 PROPERTIES COST 140)
  set_tests_properties(test_convergence PROPERTIES COST 70)
  set_tests_properties(test_ordering_case2 PROPERTIES COST 60)
  set_tests_properties(test_csv_contours PROPERTIES COST 30)
  target_compile_definitions(test_learning_claims PRIVATE
    CONTOUR_CONTOURS_DIR="${contour_SOURCE_DIR}/sim_host/contours")
endif()

# The analysis tool's mathematics (contour/sim/analysis.hpp) on closed-form plants:
# host study code (dynamic Eigen), label sim like the other host tools' suites.
# Dynamic-size Eigen at -O2/-O3 trips GCC 12's flow-insensitive -Wnull-dereference and
# -Wstringop-overread inside Eigen's packet loads (no such path exists): host tools only.
contour_add_suite(test_analysis LABEL sim LIBRARIES contour_sim_host TESTS
  test_analysis test_analysis.cpp)
# (A source property: it comes after the warning flags on the command line.)
if(TARGET test_analysis)
set_property(SOURCE ${CMAKE_CURRENT_BINARY_DIR}/test_analysis_suites.cpp APPEND PROPERTY COMPILE_OPTIONS
  $<$<CXX_COMPILER_ID:GNU>:-Wno-null-dereference> $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overread>)
endif()

# The analysis tool on the host plant: Theorem 1's condition for the default design
# (tests/sim/analysis_claims.cmake), six runs of contour_analyze.
if(TARGET contour_analyze)
  add_test(NAME analysis_claims COMMAND ${CMAKE_COMMAND} -DANALYZE=$<TARGET_FILE:contour_analyze>
           -DOUT=${CMAKE_CURRENT_BINARY_DIR}/analysis_claims -P ${CMAKE_CURRENT_SOURCE_DIR}/analysis_claims.cmake)
  set_tests_properties(analysis_claims PROPERTIES LABELS sim COST 40)
endif()

# ./run seeds (sim_host/tools/seed_stats.py): its statistics against figures derived by
# hand, from a stand-in for contour_sim (tests/sim/test_seed_stats.py). Debian's python3.
find_program(CONTOUR_PYTHON3 python3)
if(CONTOUR_PYTHON3 AND NOT CONTOUR_SANITIZE)
  add_test(NAME seed_stats COMMAND ${CONTOUR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_seed_stats.py
           ${contour_SOURCE_DIR}/sim_host/tools/seed_stats.py)
  set_tests_properties(seed_stats PROPERTIES LABELS sim COST 7)
endif()
