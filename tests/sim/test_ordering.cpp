// The controllers' order with the seeded noise and disturbance of the parameter set,
// default learning design, seeds 1, 2 and 3, passes 10 and 30:
// - Case 1 (ellipse): C4 has the lowest of C2..C4 on all five indexes of Section IV-A.
// - Case 2 (astroid): C4 is below C3 on eps_p rms and max. (Against C2 it is not
//   ordered: there the non-repeating error dominates what either law leaves, and the
//   two are within their seed-to-seed scatter; README, "The learning design".)
// - No update is refused in these nominal runs.
#include "sim/claims_support.hpp"

#include <doctest/doctest.h>

namespace {

void check_order(const char* case_name, int pass, std::uint64_t seed, const claims::IterationFigures& c2,
                 const claims::IterationFigures& c3, const claims::IterationFigures& c4, bool all_indexes) {
  const std::vector<double> a = claims::indexes(c2), b = claims::indexes(c3), d = claims::indexes(c4);
  MESSAGE(case_name << " seed " << seed << " pass " << pass << ": eps_p rms C2 " << a[0] << ", C3 " << b[0]
                    << ", C4 " << d[0] << " mm; max " << a[1] << ", " << b[1] << ", " << d[1]);
  for (std::size_t i = 0; i < (all_indexes ? a.size() : 2); ++i) {
    INFO(case_name << " seed " << seed << " pass " << pass << " " << claims::index_names[i] << ": C2 " << a[i]
                   << ", C3 " << b[i] << ", C4 " << d[i]);
    if (all_indexes) CHECK(d[i] < a[i]);
    CHECK(d[i] < b[i]);
  }
}

// C2, C3 and C4 for 30 passes on one case and seed; the order at passes 10 and 30.
void run_case(const char* case_name, bool all_indexes) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto c2 = claims::run(case_name, claims::Controller::joint_ilc, 30, seed, false);
    const auto c3 = claims::run(case_name, claims::Controller::ccilc, 30, seed, false);
    const auto c4 = claims::run(case_name, claims::Controller::newton_ilc, 30, seed, false);
    for (const int pass : {10, 30}) check_order(case_name, pass, seed, c2[pass], c3[pass], c4[pass], all_indexes);
    CHECK(claims::refused(c2) == 0);
    CHECK(claims::refused(c3) == 0);
    CHECK(claims::refused(c4) == 0);
  }
}

}  // namespace

TEST_CASE("Case 1: C4 lowest of C2-C4 on every index, seeds 1-3, passes 10 and 30") { run_case("ellipse", true); }

TEST_CASE("Case 2: C4 below C3 on eps_p rms and max, seeds 1-3, passes 10 and 30") { run_case("astroid", false); }
