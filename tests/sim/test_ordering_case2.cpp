// The controllers' order on Case 2 (the astroid) with the seeded noise and disturbance
// of the parameter set, default learning design, seeds 1, 2 and 3, passes 10 and 30:
// C4 is below C3 on eps_p rms and max, and no update is refused. Against C2 it is not
// ordered: the non-repeating error dominates what either law leaves there, and the two
// end within their seed-to-seed scatter (README, "What the simulation shows").
#include "sim/claims_support.hpp"

#include <doctest/doctest.h>

TEST_CASE("Case 2: C4 below C3 on eps_p rms and max, seeds 1-3, passes 10 and 30") {
  claims::check_case_order("astroid", false);
}
