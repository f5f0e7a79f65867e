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
