cmake_minimum_required(VERSION 3.22)
project(contour VERSION 0.1.0 LANGUAGES CXX)

# Task-space contouring error estimation and Newton-ILC for 6-axis manipulators.
# lib/ (with lib/core) and hal/ form one header-only library (Eigen only). On the host the project
# also builds the sim_host tools and the doctest suites; cross-compiled (toolchains/)
# it builds the port/ firmware images instead.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CONTOUR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" ON)
option(CONTOUR_ASSERTIONS "Keep assertions (no NDEBUG) in every build type" ON)
option(CONTOUR_SANITIZE "Build host code with AddressSanitizer and UBSan" OFF)
option(CONTOUR_FUZZ "Build the libFuzzer harnesses (clang)" OFF)
option(CONTOUR_COVERAGE "Instrument host code for gcov (preset host-coverage)" OFF)
set(CONTOUR_FIRMWARE_DIR "" CACHE PATH
    "Build folder of the cortex-m4f preset; when set, host tests run its images in QEMU")
set(CONTOUR_FIRMWARE_M7_DIR "" CACHE PATH
    "Build folder of the cortex-m7 preset; when set, host tests run its images in QEMU")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(cmake/contour_warnings.cmake)

add_subdirectory(lib)
add_subdirectory(hal)
include(sim_host/plant.cmake)

if(CMAKE_CROSSCOMPILING)
  add_subdirectory(port)
else()
  add_subdirectory(sim_host)
  include(CTest)
  if(BUILD_TESTING)
    add_subdirectory(tests)
  endif()
endif()

# Export so that firmware and host projects can find_package(contour) and link contour::contour.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY lib/core/include/ lib/include/ hal/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS contour contour_hal contour_core EXPORT contourTargets)
install(EXPORT contourTargets NAMESPACE contour:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contour)
configure_package_config_file(cmake/contourConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/contourConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contour)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/contourConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/contourConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/contourConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contour)
