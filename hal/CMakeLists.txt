# The hardware interfaces (encoders, joint drives, tick source): header-only, on
# contour::core alone (status codes, JointVector, pi_v).
add_library(contour_hal INTERFACE)
add_library(contour::hal ALIAS contour_hal)
target_include_directories(contour_hal INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(contour_hal INTERFACE contour_core)
target_compile_features(contour_hal INTERFACE cxx_std_17)
