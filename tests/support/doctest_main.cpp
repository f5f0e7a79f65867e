// The doctest runner shared by every host suite. Seeded random tests read their seed
// and case count from the environment (CONTOUR_SEED, CONTOUR_CASES) through
// tests/support/random.hpp, so a failure can be replayed.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>
