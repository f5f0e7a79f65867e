// Convergence of the default learning design without noise or disturbance (both
// scales 0: every pass of a controller repeats exactly what the last update changed).
// Without noise a law whose error grows has an iteration operator that is not a
// contraction, so the claim is strict: on both paper cases and for each of C2, C3 and
// C4, every pass up to pass 30 is at most 1 % above the pass before, and no update is
// refused. And the task-space law ends lowest: C4's eps_p rms at pass 30 is below
// C2's and C3's on both cases.
#include "sim/claims_support.hpp"

#include <doctest/doctest.h>

#include <cstdio>

TEST_CASE("Deterministic: every pass at most 1 % above the one before, on both cases, C2-C4") {
  for (const char* case_name : {"astroid", "ellipse"}) {
    double last[3] = {0, 0, 0};
    int i = 0;
    for (const claims::Controller c :
         {claims::Controller::joint_ilc, claims::Controller::ccilc, claims::Controller::newton_ilc}) {
      const std::vector<claims::IterationFigures> p = claims::run(case_name, c, 30, 1, true);
      INFO(case_name << " " << contour::sim::controller_label(c));
      double worst_rise = 0;
      for (std::size_t j = 1; j < p.size(); ++j) {
        const double rise = p[j].eps_p_rms_mm / p[j - 1].eps_p_rms_mm;
        worst_rise = std::max(worst_rise, rise);
        CAPTURE(j);
        CHECK(rise <= 1.01);
      }
      CHECK(claims::refused(p) == 0);
      CHECK(p.back().eps_p_rms_mm < p.front().eps_p_rms_mm);
      MESSAGE(case_name << " " << contour::sim::controller_label(c) << ": eps_p rms " << p.front().eps_p_rms_mm
                        << " -> " << p[10].eps_p_rms_mm << " (pass 10) -> " << p.back().eps_p_rms_mm
                        << " mm (pass 30), largest pass-to-pass ratio " << worst_rise);
      last[i++] = p.back().eps_p_rms_mm;
    }
    INFO(case_name << ": pass 30 eps_p rms C2 " << last[0] << ", C3 " << last[1] << ", C4 " << last[2] << " mm");
    CHECK(last[2] < last[0]);
    CHECK(last[2] < last[1]);
  }
}
