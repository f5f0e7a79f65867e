// Multi-pass experiments for the learning claims (tests/sim/test_convergence.cpp,
// test_ordering_case1.cpp, test_ordering_case2.cpp, test_csv_contours.cpp): the default learning design, one
// parameter set, seeded noise and disturbance (or both off: deterministic).
#pragma once

#include <contour/sim/experiment.hpp>

#include <doctest/doctest.h>

#include <cstdio>
#include <string>
#include <vector>

namespace claims {

using contour::sim::Controller;
using contour::sim::ExperimentOptions;
using contour::sim::ExperimentResult;
using contour::sim::IterationFigures;

inline std::vector<IterationFigures> run(const std::string& case_name, Controller c, int iterations,
                                         std::uint64_t seed, bool deterministic) {
  ExperimentOptions o;
  o.case_name = case_name;
  o.controller = c;
  o.iterations = iterations;
  o.seed = seed;
  o.progress = false;
  o.plots = false;
  if (deterministic) {
    o.noise_scale = 0;
    o.disturbance_scale = 0;
  }
  const ExperimentResult r = contour::sim::run_experiment(o);
  INFO(case_name << " " << contour::sim::controller_name(c) << ": " << r.error);
  REQUIRE(r.exit_code == 0);
  REQUIRE(static_cast<int>(r.passes.size()) == iterations + 1);
  return r.passes;
}

// The five indexes of Section IV-A of one pass, in the paper's order.
inline std::vector<double> indexes(const IterationFigures& f) {
  return {f.eps_p_rms_mm, f.eps_p_max_mm, f.dphi_rms_mrad, f.dtheta_rms_mrad, f.dpsi_rms_mrad};
}
inline const char* const index_names[] = {"eps_p rms", "eps_p max", "dphi rms", "dtheta rms", "dpsi rms"};

inline int refused(const std::vector<IterationFigures>& passes) {
  int n = 0;
  // The last pass has no update after it.
  for (std::size_t j = 0; j + 1 < passes.size(); ++j) n += passes[j].accepted ? 0 : 1;
  return n;
}

// The order of C2..C4 at one pass: C4 below C3 on eps_p rms and max, and (all_indexes)
// below C2 and C3 on all five indexes.
inline void check_order(const char* case_name, int pass, std::uint64_t seed, const IterationFigures& c2,
                        const IterationFigures& c3, const IterationFigures& c4, bool all_indexes) {
  const std::vector<double> a = indexes(c2), b = indexes(c3), d = indexes(c4);
  MESSAGE(case_name << " seed " << seed << " pass " << pass << ": eps_p rms C2 " << a[0] << ", C3 " << b[0]
                    << ", C4 " << d[0] << " mm; max " << a[1] << ", " << b[1] << ", " << d[1]);
  for (std::size_t i = 0; i < (all_indexes ? a.size() : 2); ++i) {
    INFO(case_name << " seed " << seed << " pass " << pass << " " << index_names[i] << ": C2 " << a[i] << ", C3 "
                   << b[i] << ", C4 " << d[i]);
    if (all_indexes) CHECK(d[i] < a[i]);
    CHECK(d[i] < b[i]);
  }
}

// C2, C3 and C4 for 30 passes on one case, seeds 1-3, with the noise and disturbance of
// the parameter set; the order at passes 10 and 30, and no refused update.
inline void check_case_order(const char* case_name, bool all_indexes) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto c2 = run(case_name, Controller::joint_ilc, 30, seed, false);
    const auto c3 = run(case_name, Controller::ccilc, 30, seed, false);
    const auto c4 = run(case_name, Controller::newton_ilc, 30, seed, false);
    for (const int pass : {10, 30}) check_order(case_name, pass, seed, c2[pass], c3[pass], c4[pass], all_indexes);
    CHECK(refused(c2) == 0);
    CHECK(refused(c3) == 0);
    CHECK(refused(c4) == 0);
  }
}

}  // namespace claims
