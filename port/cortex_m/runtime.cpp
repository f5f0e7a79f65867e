// The C and C++ runtime hooks a freestanding image needs, defined here so that the
// linker never pulls newlib's versions (which reach for stdio, signals or malloc).
#include <contour/port/console.hpp>
#include <contour/port/semihosting.hpp>

extern "C" {

// The image ends through semihosting and never runs static destructors, so there is
// nothing to register. (The toolchain builds with -fno-use-cxa-atexit, so the
// compiler registers destructors through atexit, not __cxa_atexit.)
int atexit(void (*)()) { return 0; }

// newlib's exit() ends here.
[[noreturn]] void _exit(int status) { contour::port::semihosting_exit(status); }

// newlib's abort() raises SIGABRT, which needs _kill and _getpid; exit as a shell
// reports SIGABRT instead.
[[noreturn]] void abort() {
  contour::port::write_line("ABORT");
  contour::port::semihosting_exit(134);
}

// assert() in builds with assertions on; newlib's version formats with fiprintf.
[[noreturn]] void __assert_func(const char* file, int line, const char* function,
                                const char* expression) {
  contour::port::write("ASSERT ");
  contour::port::write(file);
  contour::port::write(":");
  contour::port::write_int(line);
  contour::port::write(" ");
  contour::port::write(function != nullptr ? function : "?");
  contour::port::write(": ");
  contour::port::write_line(expression);
  contour::port::semihosting_exit(134);
}

// libsupc++'s version calls std::terminate, which drags in exception support.
[[noreturn]] void __cxa_pure_virtual() {
  contour::port::write_line("PURE VIRTUAL CALL");
  contour::port::semihosting_exit(134);
}

}  // extern "C"
