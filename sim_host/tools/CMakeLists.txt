# The pil image's table generator, a host program that the cross build runs
# (port/firmware/CMakeLists.txt builds this folder as an ExternalProject with the
# host's compiler). Its own small project: the library's targets and the project's
# warning policy, nothing of the cross toolchain.
cmake_minimum_required(VERSION 3.22)
project(contour_pil_tables LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
option(CONTOUR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" ON)
option(CONTOUR_ASSERTIONS "Keep assertions (no NDEBUG) in every build type" ON)
get_filename_component(contour_root "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(${contour_root}/cmake/contour_warnings.cmake)
add_subdirectory(${contour_root}/lib lib)
add_subdirectory(${contour_root}/hal hal)

add_executable(pil_make_tables pil_make_tables.cpp)
target_link_libraries(pil_make_tables PRIVATE contour::contour contour_build_flags)
