# The analysis of the default learning design on the host plant (`./run analyze`):
# cmake -DANALYZE=<contour_analyze> -DOUT=<dir> -P analysis_claims.cmake
# For both paper cases and C2, C3, C4: the spectral radius of the lifted iteration
# (Theorem 1) below 1; for C2 also its largest singular value (monotone convergence of
# the correction's 2-norm). C3's and C4's largest singular values are printed, not
# asserted: above 1 in any fixed norm (README, "Analysis").
cmake_minimum_required(VERSION 3.19)
set(failed "")
foreach(case ellipse astroid)
  foreach(controller joint-ilc ccilc newton-ilc)
    set(dir "${OUT}/${case}_${controller}")
    execute_process(COMMAND "${ANALYZE}" --case ${case} --controller ${controller} --no-plots --out "${dir}"
                    RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "contour_analyze --case ${case} --controller ${controller} exited ${rc}: ${err}")
    endif()
    file(READ "${dir}/analysis.json" json)
    string(JSON rho GET "${json}" spectral_radius)
    string(JSON residual GET "${json}" spectral_radius_ritz_residual)
    string(JSON sigma GET "${json}" max_singular_value)
    string(JSON fit GET "${json}" model_fit_error_pct)
    message(STATUS "${case} ${controller}: model fit error ${fit} %, spectral radius ${rho} (Ritz residual ${residual}), largest singular value ${sigma}")
    # CMake compares numbers as integers or doubles (if(... LESS ...) takes reals).
    if(NOT rho LESS 1)
      string(APPEND failed "  ${case} ${controller}: spectral radius ${rho} >= 1\n")
    endif()
    if(controller STREQUAL "joint-ilc" AND NOT sigma LESS 1)
      string(APPEND failed "  ${case} ${controller}: largest singular value ${sigma} >= 1\n")
    endif()
  endforeach()
endforeach()
if(failed)
  message(FATAL_ERROR "analysis of the default design:\n${failed}")
endif()
