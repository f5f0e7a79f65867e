// Multi-pass experiments for the learning claims (tests/sim/test_convergence.cpp,
// test_ordering.cpp, test_csv_contours.cpp): the default learning design, one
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

}  // namespace claims
