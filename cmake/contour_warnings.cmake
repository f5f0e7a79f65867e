# Project-wide warning and assertion policy, applied to the targets the project builds
# (not to consumers of the exported library).
add_library(contour_build_flags INTERFACE)
target_compile_options(contour_build_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Wnon-virtual-dtor
  -Wcast-align -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough
  $<$<BOOL:${CONTOUR_WARNINGS_AS_ERRORS}>:-Werror>)
if(CONTOUR_ASSERTIONS)
  target_compile_options(contour_build_flags INTERFACE -UNDEBUG)
endif()
if(CONTOUR_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  # float-cast-overflow (a float-to-integer conversion out of the integer's range,
  # undefined behaviour) is asked for by name: g++'s -fsanitize=undefined leaves it out
  # (the preset host-asan builds with clang, whose set includes it).
  # -fno-sanitize=object-size: UBSan's check of an access against the object size the
  # compiler can prove; AddressSanitizer checks every access against the real bounds of
  # its heap, stack or global object, which covers it, and in Eigen's inlined
  # fixed-size code object-size alone doubles the suites' run time. Every other UBSan
  # check stays on.
  # -fno-sanitize-recover=all: every report aborts its test.
  target_compile_options(contour_build_flags INTERFACE
    -fsanitize=address,undefined,float-cast-overflow -fno-sanitize=object-size -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  target_link_options(contour_build_flags INTERFACE -fsanitize=address,undefined,float-cast-overflow)
endif()
if(CONTOUR_COVERAGE AND NOT CMAKE_CROSSCOMPILING)
  # Line and branch coverage by gcov at -O1: code inlined early keeps its header lines, and
  # Eigen stays fast enough for the simulation suites (-fno-inline made them time out).
  target_compile_options(contour_build_flags INTERFACE --coverage -O1)
  target_link_options(contour_build_flags INTERFACE --coverage)
endif()
