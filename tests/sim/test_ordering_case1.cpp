// The controllers' order on Case 1 (the ellipse) with the seeded noise and disturbance
// of the parameter set, default learning design, seeds 1, 2 and 3, passes 10 and 30:
// C4 has the lowest of C2..C4 on all five indexes of Section IV-A, and no update is
// refused in these nominal runs.
#include "sim/claims_support.hpp"

#include <doctest/doctest.h>

TEST_CASE("Case 1: C4 lowest of C2-C4 on every index, seeds 1-3, passes 10 and 30") {
  claims::check_case_order("ellipse", true);
}
