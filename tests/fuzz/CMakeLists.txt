# libFuzzer harnesses (clang, preset host-fuzz): each fuzz_<name> runs its corpus
# (tests/fuzz/corpus/<name>/, the kept regression inputs) and then fuzzes (a fixed
# number of runs, or CONTOUR_FUZZ_SECONDS) as one CTest test, fuzz_<name>. `./run fuzz` runs them
# longer. A crash, a sanitizer report, a hang (-timeout) or a harness's own check of an
# ok status with a non-finite or out-of-contract output fails the test.
set(CONTOUR_FUZZ_SECONDS 0 CACHE STRING "seconds each fuzzer runs (0: a fixed number of runs instead)")
# By default (./run test) each fuzzer makes CONTOUR_FUZZ_RUNS runs from seed 1: the same
# inputs on every machine, so a test result does not depend on the machine's speed.
set(CONTOUR_FUZZ_RUNS 3000 CACHE STRING "runs of each fuzzer when CONTOUR_FUZZ_SECONDS is 0")
if(CONTOUR_FUZZ_SECONDS GREATER 0)
  set(fuzz_budget -max_total_time=${CONTOUR_FUZZ_SECONDS})
else()
  set(fuzz_budget -runs=${CONTOUR_FUZZ_RUNS} -seed=1)
endif()
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
foreach(name csv cee q_filter learning ik)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE contour_sim_host contour_build_flags)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE ${fuzz_flags})
  target_link_options(fuzz_${name} PRIVATE ${fuzz_flags})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work_${name})
  add_test(NAME fuzz_${name}
    COMMAND ${CMAKE_COMMAND} -E env UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
            sh -c "mkdir -p '${work}' && exec '$<TARGET_FILE:fuzz_${name}>' ${fuzz_budget} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix='${work}/' '${work}' '${corpus}'")
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
