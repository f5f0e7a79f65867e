# The vocabulary every other target shares: status codes, the fixed-size Eigen types
# with the scalar helpers, and Span. Header-only, Eigen only; depends on nothing of the
# project, so the dependencies run one way: sim_host/port -> contour -> hal -> core.
add_library(contour_core INTERFACE)
add_library(contour::core ALIAS contour_core)
target_include_directories(contour_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(contour_core INTERFACE Eigen3::Eigen)
target_compile_features(contour_core INTERFACE cxx_std_17)
# Fixed-size Eigen objects only; keep Eigen's own debug asserts in checked builds.
target_compile_definitions(contour_core INTERFACE EIGEN_MPL2_ONLY)
