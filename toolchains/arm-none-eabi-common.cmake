# What the arm-none-eabi toolchains of the project share (arm-none-eabi-cortex-m4f.cmake,
# arm-none-eabi-cortex-m7.cmake): the compilers, the flags and their reasons, the
# emulator. The including file sets CMAKE_SYSTEM_PROCESSOR, CONTOUR_CPU_FLAGS,
# CONTOUR_QEMU_MACHINE and the port's board (CONTOUR_PORT_BOARD, CONTOUR_PORT_TARGET).
set(CMAKE_SYSTEM_NAME Generic)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "")
# The compiler cannot link a test program without our startup code and linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# CONTOUR_CPU_FLAGS (the including toolchain's) go in every compile and link line:
# libgcc, newlib and libstdc++ are chosen by them (the multilib), and a mismatch fails
# the link.
# -fno-threadsafe-statics: single core, no RTOS, so no __cxa_guard_* locking.
# -fno-use-cxa-atexit: static destructors go through atexit(), which the port
#   defines as a no-op (an image ends through semihosting, never by returning).
# -fstack-usage: a .su file beside each object gives the stack use of each function;
# -fcallgraph-info=su: a .ci file (VCG graph) of its calls, with the same frame sizes.
#   port/audit/audit.py walks them for the worst-case stack of a path (./run audit).
#   contour_firmware.cmake adds both to the firmware targets of a build folder whose
#   cache predates them.
set(CMAKE_CXX_FLAGS_INIT
  "${CONTOUR_CPU_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su")
set(CMAKE_C_FLAGS_INIT "${CONTOUR_CPU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_ASM_FLAGS_INIT "${CONTOUR_CPU_FLAGS}")
# -O3 for Release, as CMake's own default: on this in-order core without a cache the
# image's hot paths are chains of small inline functions (Eigen's fixed-size
# expressions, the link step), which -O2's inliner leaves as calls; `./run bench`'s
# target figures give the measured difference. A cache entry, because CMake appends its
# own -O3 to any *_FLAGS_RELEASE_INIT. -fno-math-errno: the library reads no errno, so
# sqrtf is the VSQRT instruction alone, without a library call kept for errno.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -fno-math-errno -DNDEBUG" CACHE STRING "Flags of Release builds")
set(CMAKE_C_FLAGS_RELEASE "-O3 -fno-math-errno -DNDEBUG" CACHE STRING "Flags of Release builds")
# -nostartfiles: the port brings its own reset handler and C++ start-up (no crt0).
# nano.specs: newlib-nano and libstdc++_nano (whose internal "throws" call abort()).
# No nosys.specs and no rdimon.specs on purpose: a call that needs a system call
# (printf, fopen, ...) stays an undefined reference and fails the link. The port adds
# the linker script, a map per image and the heap/exception audit
# (port/cmake/contour_firmware.cmake).
set(CMAKE_EXE_LINKER_FLAGS_INIT "${CONTOUR_CPU_FLAGS} -nostartfiles --specs=nano.specs -Wl,--gc-sections")

# Eigen is a header-only host package; find it in the host's prefix.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# How to run an image of this build (e.g. add_test in a cross project). Semihosting
# output arrives on QEMU's stderr; the image's exit code becomes QEMU's.
set(CMAKE_CROSSCOMPILING_EMULATOR
  qemu-system-arm;-M;${CONTOUR_QEMU_MACHINE};-nographic;-monitor;none;-serial;none;-semihosting-config;enable=on,target=native;-kernel
  CACHE STRING "")
