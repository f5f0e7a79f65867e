// A scope in which any heap use is counted (tests/support/alloc_counter.hpp) and
// Eigen's own allocations assert (EIGEN_RUNTIME_NO_MALLOC must be defined by the test).
#pragma once

#include "support/alloc_counter.hpp"

#include <Eigen/Core>

namespace contour::test {

// Arms the counting allocator, then forbids Eigen's heap; undone in reverse order.
class NoHeapRegion {
 public:
  NoHeapRegion() { Eigen::internal::set_is_malloc_allowed(false); }
  ~NoHeapRegion() { Eigen::internal::set_is_malloc_allowed(true); }
  NoHeapRegion(const NoHeapRegion&) = delete;
  NoHeapRegion& operator=(const NoHeapRegion&) = delete;
  [[nodiscard]] alloc::Counts counts() const { return guard_.counts(); }

 private:
  alloc::Guard guard_;  // constructed (armed) before the body, destroyed after it
};

}  // namespace contour::test
