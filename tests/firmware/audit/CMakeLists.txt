# The static-memory audit (port/audit/audit.py, issue 6) as CTest tests, label firmware:
#
#  firmware_audit                   audits every image of the cortex-m4f build (and the
#                                   slope probes it builds in ./probes) and fails when an
#                                   image has a heap symbol, does not fit the flash, or
#                                   its RAM plus its worst-case (or reserved) stack does
#                                   not fit the 128 KB of SRAM, or a stack is unbounded.
#                                   Report: ./out/audit.json, ./out/audit.txt.
#  firmware_m7_audit                the same checks of the cortex-m7 build's images
#                                   against its part (512 KB AXI SRAM): ./out_m7/.
#  firmware_audit_heap_scan_finds_heap   the nm scan names malloc/new/delete in an object
#                                   that uses them (heap_probe.cpp, built by the audit).
#  firmware_audit_check_*           the checker on synthetic reports: accepts a good one,
#                                   rejects heap symbols, RAM + stack over the part and an
#                                   unbounded stack.
find_program(CONTOUR_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(CONTOUR_PYTHON3 NAMES python3)
if(NOT CONTOUR_PYTHON3)
  message(STATUS "python3 not found: no firmware audit tests")
  return()
endif()
set(audit_tool ${contour_SOURCE_DIR}/port/audit/audit.py)

# <report>:<a line the checker must print>; the good report must pass as a whole.
foreach(case
    "ok:\\[ok\\] synthetic: RAM \\+ worst-case stack fit"
    "heap:\\[FAIL\\] synthetic: no heap symbols \\(_malloc_r\\)"
    "ram_plus_stack:\\[FAIL\\] synthetic: RAM \\+ worst-case stack fit \\(125000 \\+ 7000 of 131072 B\\)"
    "unbounded:\\[FAIL\\] synthetic: worst-case stack bounded \\(unbounded: recursion")
  string(FIND "${case}" ":" colon)
  string(SUBSTRING "${case}" 0 ${colon} report)
  math(EXPR start "${colon} + 1")
  string(SUBSTRING "${case}" ${start} -1 expected)
  add_test(NAME firmware_audit_check_${report} COMMAND ${CONTOUR_PYTHON3} ${audit_tool}
    --check-json ${CMAKE_CURRENT_SOURCE_DIR}/report_${report}.json)
  set_tests_properties(firmware_audit_check_${report} PROPERTIES LABELS firmware TIMEOUT 60)
  if(report STREQUAL "ok")
    set_tests_properties(firmware_audit_check_${report} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}"
      FAIL_REGULAR_EXPRESSION "FAIL")
  else()
    # The failing line, and a non-zero exit (WILL_FAIL would also pass on a crash).
    set_tests_properties(firmware_audit_check_${report} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}")
  endif()
endforeach()

if(NOT CONTOUR_FIRMWARE_DIR OR NOT CONTOUR_ARM_GXX)
  return()
endif()
set(probe_build ${CMAKE_CURRENT_BINARY_DIR}/probes)
add_test(NAME firmware_audit COMMAND ${CONTOUR_PYTHON3} ${audit_tool}
  --build ${CONTOUR_FIRMWARE_DIR} --source ${contour_SOURCE_DIR} --probe-build ${probe_build}
  --heap-probe ${CMAKE_CURRENT_SOURCE_DIR}/heap_probe.cpp --out ${CMAKE_CURRENT_BINARY_DIR}/out --check)
# It builds a copy of the pil image twice, and the probes: allow for a slow machine.
# COST (seconds measured on 2 cores): ctest starts the costliest tests first.
set_tests_properties(firmware_audit PROPERTIES LABELS firmware TIMEOUT 1800 COST 110
  FIXTURES_SETUP firmware_audit RESOURCE_LOCK firmware_audit_build)
# The Cortex-M7 build's images against its part (2 MB flash, 512 KB AXI SRAM): every
# check of every image (heap symbols, flash, RAM + stack, bounded stacks). Its RAM slope
# and the longest contour it learns come from `./run audit --target cortex-m7` (two
# more links of the double pil image, not repeated here).
if(CONTOUR_FIRMWARE_M7_DIR)
  add_test(NAME firmware_m7_audit COMMAND ${CONTOUR_PYTHON3} ${audit_tool}
    --build ${CONTOUR_FIRMWARE_M7_DIR} --source ${contour_SOURCE_DIR} --no-slope
    --out ${CMAKE_CURRENT_BINARY_DIR}/out_m7 --check)
  set_tests_properties(firmware_m7_audit PROPERTIES LABELS firmware TIMEOUT 600 COST 15)
endif()
add_test(NAME firmware_audit_heap_scan_finds_heap COMMAND ${CONTOUR_PYTHON3} ${audit_tool}
  --heap-scan ${probe_build}/CMakeFiles/audit_heap_probe.dir)
set_tests_properties(firmware_audit_heap_scan_finds_heap PROPERTIES LABELS firmware TIMEOUT 60
  PASS_REGULAR_EXPRESSION "heap symbol _ZdlPvj .*heap symbol _Znwj .*heap symbol malloc "
  FIXTURES_REQUIRED firmware_audit)
