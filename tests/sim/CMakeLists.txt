# The fault campaign: each fault injected mid-pass into the servo running the plant, with
# its expected safe outcome; prints the campaign table. A few short passes: label unit,
# so the sanitizers see the fault paths of servo, plant and learning together.
contour_add_suite(test_fault_campaign LIBRARIES contour_sim_host TESTS
  test_fault_campaign test_fault_campaign.cpp)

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
  test_ordering test_ordering.cpp
  test_csv_contours test_csv_contours.cpp)
if(TARGET test_learning_claims)
  target_compile_definitions(test_learning_claims PRIVATE
    CONTOUR_CONTOURS_DIR="${contour_SOURCE_DIR}/sim_host/contours")
endif()

# The analysis tool's mathematics (contour/sim/analysis.hpp) on closed-form plants.
# Dynamic-size Eigen at -O2/-O3 trips GCC 12's flow-insensitive -Wnull-dereference and
# -Wstringop-overread inside Eigen's packet loads (no such path exists): host tools only.
contour_add_suite(test_analysis LIBRARIES contour_sim_host TESTS
  test_analysis test_analysis.cpp)
# (A source property: it comes after the warning flags on the command line.)
set_property(SOURCE ${CMAKE_CURRENT_BINARY_DIR}/test_analysis_suites.cpp APPEND PROPERTY COMPILE_OPTIONS
  $<$<CXX_COMPILER_ID:GNU>:-Wno-null-dereference> $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overread>)
