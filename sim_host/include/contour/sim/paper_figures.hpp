// The paper's measured results on the COMAU Racer3 (Tables I and II, final iteration),
// carried by the project so that the demo can print them beside the simulation's.
// Units: eps_p in mm, orientation errors in mrad.
#pragma once

#include <array>

namespace contour::sim {

struct PaperRow {
  const char* controller;  // C1 .. C4
  double eps_p_rms_mm;
  double eps_p_max_mm;
  double dphi_rms_mrad;
  double dtheta_rms_mrad;
  double dpsi_rms_mrad;
};

// Table I: Case 1, the spatial ellipse of eq. (29) at a constant feed of 0.15 m/s.
inline constexpr std::array<PaperRow, 4> paper_table_case1{{
    {"C1", 0.383, 0.857, 0.773, 0.812, 0.195},
    {"C2", 0.109, 0.318, 0.412, 0.215, 0.239},
    {"C3", 0.102, 0.315, 0.119, 0.174, 0.075},
    {"C4", 0.0929, 0.248, 0.0337, 0.161, 0.0282},
}};

// Table II: Case 2, the spatial astroid of eq. (30), period 2 s.
inline constexpr std::array<PaperRow, 4> paper_table_case2{{
    {"C1", 0.553, 1.45, 6.96, 1.69, 0.504},
    {"C2", 0.0541, 0.238, 0.869, 0.213, 0.0629},
    {"C3", 0.0718, 0.353, 8.74, 1.97, 0.526},
    {"C4", 0.0381, 0.165, 0.413, 0.127, 0.0309},
}};

}  // namespace contour::sim
