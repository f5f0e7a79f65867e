# Suites of the analytic paper cases (lib/include/contour/paper_cases.hpp), of the
# sampled reference built from them (reference.hpp) and of the CSV contour reader
# (sim_host/include/contour/sim/csv_reference.hpp). Test names all contain
# "reference", so `ctest -R reference` runs exactly these.
contour_add_test(test_reference_paper_cases test_paper_cases.cpp)
contour_add_test(test_reference_sampled test_sampled_reference.cpp)
contour_add_test(test_reference_csv test_csv_reference.cpp)
target_link_libraries(test_reference_csv PRIVATE contour_sim_host)
contour_add_test(test_reference_errors test_reference_errors.cpp)
