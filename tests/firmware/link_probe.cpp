// Link audit probe. Built once per probe with one CONTOUR_PROBE_* define: the control
// build defines none of the forbidden uses and must link; every other build adds one
// and must fail with "undefined reference to `__wrap_<symbol>'" (see
// port/cmake/contour_firmware.cmake). Everything else is identical, so a failure can
// only come from that one use.
#include <contour/port/console.hpp>

#include <cstddef>
#include <cstdio>
#include <cstdlib>

namespace {

// volatile: keeps each allocation or call from being optimised away.
void* volatile sink = nullptr;
volatile std::size_t index_source = 7;

#if defined(CONTOUR_PROBE_VIRTUAL_DESTRUCTOR)
// A virtual destructor makes the compiler emit a deleting destructor that calls
// operator delete(void*, size_t), even if no object is ever deleted.
struct Interface {
  virtual ~Interface() = default;
  virtual int value() const = 0;
};
struct Implementation final : Interface {
  int value() const override { return 42; }
};
Implementation implementation;
Interface* volatile interface = &implementation;
#endif

}  // namespace

int main() {
#if defined(CONTOUR_PROBE_MALLOC)
  sink = std::malloc(16);  // must fail: __wrap_malloc
#elif defined(CONTOUR_PROBE_NEW)
  sink = new int(42);  // must fail: __wrap__Znwj
#elif defined(CONTOUR_PROBE_VIRTUAL_DESTRUCTOR)
  contour::port::write_int(interface->value());  // must fail: __wrap__ZdlPvj
#elif defined(CONTOUR_PROBE_THROW)
  // This probe alone is compiled with -fexceptions, as a file that re-enabled them
  // would be: must fail: __wrap___cxa_allocate_exception. (A throw inside the
  // library, as in std::array::at, is not one: libstdc++_nano is built without
  // exceptions and calls abort(); fault_probe.cpp checks that path.)
  if (index_source > 3) throw 42;
#elif defined(CONTOUR_PROBE_PRINTF)
  std::printf("%d\n", 42);  // newlib's stdio allocates its buffers: __wrap__malloc_r
#else
  // control: the same image without a forbidden use
  static int static_object = 0;
  sink = &static_object;
#endif
  contour::port::write_line("link probe ran");
  return 0;
}
