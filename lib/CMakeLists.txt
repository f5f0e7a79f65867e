# The algorithms: header-only, Eigen only, no heap, no exceptions, no RTTI.
# lib/core holds what they share with hal/ (status, types, span).
add_subdirectory(core)
add_library(contour INTERFACE)
add_library(contour::contour ALIAS contour)
target_include_directories(contour INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(contour INTERFACE contour_core contour_hal)
target_compile_features(contour INTERFACE cxx_std_17)
