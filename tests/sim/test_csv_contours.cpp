// Contours unlike the paper's, read through the CSV path as a user's would be
// (sim_host/contours: a square with sharp corners, a self-crossing figure eight, a 3-D
// helix), default learning design, seed 1, 10 passes: C4 is below C3 on eps_p rms and
// max, and no update is refused. The figures of C2 are printed beside them (C4 and C2
// end within a few per cent of each other on these contours; README).
#include "sim/claims_support.hpp"

#include <doctest/doctest.h>

#include <string>

TEST_CASE("CSV contours: C4 below C3 at pass 10") {
  for (const char* name : {"square", "figure8", "helix"}) {
    const std::string file = std::string(CONTOUR_CONTOURS_DIR) + "/" + name + ".csv";
    const auto c2 = claims::run(file, claims::Controller::joint_ilc, 10, 1, false);
    const auto c3 = claims::run(file, claims::Controller::ccilc, 10, 1, false);
    const auto c4 = claims::run(file, claims::Controller::newton_ilc, 10, 1, false);
    MESSAGE(name << " pass 10: eps_p rms C2 " << c2[10].eps_p_rms_mm << ", C3 " << c3[10].eps_p_rms_mm << ", C4 "
                 << c4[10].eps_p_rms_mm << " mm; max " << c2[10].eps_p_max_mm << ", " << c3[10].eps_p_max_mm << ", "
                 << c4[10].eps_p_max_mm);
    INFO(name);
    CHECK(c4[10].eps_p_rms_mm < c3[10].eps_p_rms_mm);
    CHECK(c4[10].eps_p_max_mm < c3[10].eps_p_max_mm);
    CHECK(claims::refused(c2) == 0);
    CHECK(claims::refused(c3) == 0);
    CHECK(claims::refused(c4) == 0);
  }
}
