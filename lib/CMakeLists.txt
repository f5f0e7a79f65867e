# The algorithms: header-only, Eigen only, no heap, no exceptions, no RTTI.
add_library(contour INTERFACE)
add_library(contour::contour ALIAS contour)
target_include_directories(contour INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(contour INTERFACE Eigen3::Eigen contour_hal)
target_compile_features(contour INTERFACE cxx_std_17)
# Fixed-size Eigen objects only; keep Eigen's own debug asserts in checked builds.
target_compile_definitions(contour INTERFACE EIGEN_MPL2_ONLY)
