// The counting global allocator of alloc_counter.hpp. Link into one executable only:
// it replaces the program's operator new/delete and (unless operators-only) its C
// allocator, as the glibc manual's "Replacing malloc" allows: malloc, free, calloc,
// realloc, plus aligned_alloc, posix_memalign, memalign, valloc and pvalloc.
#include "support/alloc_counter.hpp"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

#if !defined(CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY)
// glibc's own allocator entry points (exported by libc.so.6, not declared in headers).
extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* ptr, std::size_t size) noexcept;
void __libc_free(void* ptr) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;
void* __libc_valloc(std::size_t size) noexcept;
void* __libc_pvalloc(std::size_t size) noexcept;
}
#endif

namespace {

// Constant-initialized, so usable by allocations made before main().
std::atomic<bool> armed{false};
std::atomic<long> allocation_count{0};
std::atomic<long> release_count{0};

inline void note_allocation() noexcept {
  if (armed.load(std::memory_order_relaxed)) allocation_count.fetch_add(1, std::memory_order_relaxed);
}

inline void note_release(const void* ptr) noexcept {
  if (ptr != nullptr && armed.load(std::memory_order_relaxed)) release_count.fetch_add(1, std::memory_order_relaxed);
}

#if !defined(CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY)
inline void* raw_malloc(std::size_t size) noexcept { return __libc_malloc(size); }
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  return __libc_memalign(alignment, size);
}
inline void raw_free(void* ptr) noexcept { __libc_free(ptr); }
#else
inline void* raw_malloc(std::size_t size) noexcept { return std::malloc(size); }
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  // aligned_alloc wants a size that is a multiple of the alignment.
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
inline void raw_free(void* ptr) noexcept { std::free(ptr); }
#endif

void* checked_new(std::size_t size) {
  note_allocation();
  void* p = raw_malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void* checked_new_aligned(std::size_t size, std::align_val_t alignment) {
  note_allocation();
  std::size_t a = static_cast<std::size_t>(alignment);
  if (a < sizeof(void*)) a = sizeof(void*);
  void* p = raw_aligned(a, size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void release(void* ptr) noexcept {
  note_release(ptr);
  raw_free(ptr);
}

}  // namespace

namespace contour::test::alloc {

Counts counts() noexcept {
  Counts c;
  c.allocations = allocation_count.load(std::memory_order_seq_cst);
  c.releases = release_count.load(std::memory_order_seq_cst);
  return c;
}

bool counts_c_allocator() noexcept {
#if defined(CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY)
  return false;
#else
  return true;
#endif
}

Guard::Guard() noexcept {
  allocation_count.store(0, std::memory_order_seq_cst);
  release_count.store(0, std::memory_order_seq_cst);
  armed.store(true, std::memory_order_seq_cst);
}

Guard::~Guard() { armed.store(false, std::memory_order_seq_cst); }

}  // namespace contour::test::alloc

// ----- Replaceable global allocation functions (all C++17 forms) ---------------------

void* operator new(std::size_t size) { return checked_new(size); }
void* operator new[](std::size_t size) { return checked_new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return checked_new(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return checked_new(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t alignment) { return checked_new_aligned(size, alignment); }
void* operator new[](std::size_t size, std::align_val_t alignment) { return checked_new_aligned(size, alignment); }
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  try {
    return checked_new_aligned(size, alignment);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  try {
    return checked_new_aligned(size, alignment);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* ptr) noexcept { release(ptr); }
void operator delete[](void* ptr) noexcept { release(ptr); }
void operator delete(void* ptr, const std::nothrow_t&) noexcept { release(ptr); }
void operator delete[](void* ptr, const std::nothrow_t&) noexcept { release(ptr); }
void operator delete(void* ptr, std::size_t) noexcept { release(ptr); }
void operator delete[](void* ptr, std::size_t) noexcept { release(ptr); }
void operator delete(void* ptr, std::align_val_t) noexcept { release(ptr); }
void operator delete[](void* ptr, std::align_val_t) noexcept { release(ptr); }
void operator delete(void* ptr, std::align_val_t, const std::nothrow_t&) noexcept { release(ptr); }
void operator delete[](void* ptr, std::align_val_t, const std::nothrow_t&) noexcept { release(ptr); }
void operator delete(void* ptr, std::size_t, std::align_val_t) noexcept { release(ptr); }
void operator delete[](void* ptr, std::size_t, std::align_val_t) noexcept { release(ptr); }

// ----- The C allocator ---------------------------------------------------------------

#if !defined(CONTOUR_ALLOC_COUNTER_OPERATORS_ONLY)
extern "C" {

void* malloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_malloc(size);
}

void* calloc(std::size_t count, std::size_t size) noexcept {
  note_allocation();
  return __libc_calloc(count, size);
}

void* realloc(void* ptr, std::size_t size) noexcept {
  note_allocation();
  note_release(ptr);
  return __libc_realloc(ptr, size);
}

void free(void* ptr) noexcept {
  note_release(ptr);
  __libc_free(ptr);
}

void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  return __libc_memalign(alignment, size);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

void* memalign(std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  return __libc_memalign(alignment, size);
}

void* valloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_valloc(size);
}

void* pvalloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_pvalloc(size);
}

}  // extern "C"
#endif
