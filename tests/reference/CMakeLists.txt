# The analytic paper cases (lib/include/contour/paper_cases.hpp), the sampled and compact references
# built from them (reference.hpp) and the CSV contour reader
# (sim_host/include/contour/sim/csv_reference.hpp): one suite executable, a CTest test
# per file; the names all contain "reference", so `ctest -R reference` runs exactly these.
contour_add_suite(test_reference_suite LIBRARIES contour_sim_host TESTS
  test_reference_paper_cases test_paper_cases.cpp
  test_reference_sampled test_sampled_reference.cpp
  test_reference_csv test_csv_reference.cpp
  test_reference_contour_csv test_contour_csv.cpp
  test_reference_errors test_reference_errors.cpp
  test_reference_compact test_compact_reference.cpp)
