# The experiment runner (sim_host/include/contour/sim/experiment.hpp): its errors, the
# calibration of the PID-only plant against the paper's C1 figures, and the independence
# of the figures from the learning grid. Names contain "sim": `ctest -R sim`.
contour_add_sim_test(test_sim_runner test_sim_runner.cpp)
if(TARGET test_sim_runner)
  target_link_libraries(test_sim_runner PRIVATE contour_experiment)
endif()

# The fault campaign: each fault injected mid-pass into the servo running the plant, with
# its expected safe outcome; prints the campaign table. A few short passes: label unit,
# so the sanitizers see the fault paths of servo, plant and learning together.
contour_add_test(test_fault_campaign test_fault_campaign.cpp)
target_link_libraries(test_fault_campaign PRIVATE contour_sim_host)
