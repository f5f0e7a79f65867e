// A counting global allocator for the no-heap suite (tests/test_no_heap.cpp).
//
// alloc_counter.cpp, linked into one test executable, replaces every global operator
// new/delete (plain, array, nothrow, sized, aligned) and interposes malloc, calloc,
// realloc, free, aligned_alloc, posix_memalign, memalign, valloc and pvalloc, forwarding
// to glibc's __libc_* entry points. While a Guard is alive every allocation and every
// release is counted; outside it nothing is counted.
//
// In sanitizer builds (CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY) the C allocator belongs to
// the sanitizer runtime and is not interposed; only operator new/delete are counted.
#pragma once

#include <cstddef>

namespace contour::test::alloc {

struct Counts {
  long allocations = 0;  // operator new of any form, malloc, calloc, realloc, *align*
  long releases = 0;     // operator delete of any form, free, realloc
};

// Counts since the innermost live Guard was armed.
Counts counts() noexcept;

// True when malloc & co. are interposed as well as operator new/delete.
bool counts_c_allocator() noexcept;

// Arms counting for its lifetime (not reentrant: one Guard at a time).
class Guard {
 public:
  Guard() noexcept;
  ~Guard();
  Guard(const Guard&) = delete;
  Guard& operator=(const Guard&) = delete;
  // Counts so far inside this guard.
  [[nodiscard]] Counts counts() const noexcept { return alloc::counts(); }
};

}  // namespace contour::test::alloc
