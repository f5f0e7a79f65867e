# Firmware checks, run from the HOST build:
#
# 1. The images of the cortex-m4f preset (build folder CONTOUR_FIRMWARE_DIR), run in
#    QEMU: firmware_port_smoke, firmware_fk_matches_host, firmware_feasibility_matches_host,
#    firmware_contour_load_matches_host, firmware_pil_matches_host and
#    firmware_pil_load_matches_host. Registered whenever
#    CONTOUR_FIRMWARE_DIR is set; `./run test` builds the preset before ctest, and a
#    missing image fails its test with the command that builds it.
# 2. The link audit, memory budget and fault probes (probes/), built by a throw-away
#    cross configure inside this build folder: firmware_link_*, firmware_memory_*,
#    firmware_fault_*. Registered when arm-none-eabi-g++ is installed.
# 1b. The images of the cortex-m7 preset (CONTOUR_FIRMWARE_M7_DIR; Cortex-M7 in double,
#    qemu -M mps2-an500): firmware_m7_port_smoke, firmware_m7_fk_matches_host,
#    firmware_m7_pil_matches_host_<case>, and its probes (a cross configure of their own):
#    firmware_m7_link_*, firmware_m7_memory_*, firmware_m7_fault_*.

find_program(CONTOUR_QEMU_ARM qemu-system-arm)
find_program(CONTOUR_ARM_GXX arm-none-eabi-g++)
find_program(CONTOUR_TIMEOUT timeout)

# The board and the semihosting console (its output arrives on QEMU's stderr); the
# image path goes last. A hung image is killed after 60 s.
set(qemu_command ${CONTOUR_QEMU_ARM} -M netduinoplus2 -nographic -monitor none -serial none
  -semihosting-config enable=on,target=native -kernel)
set(qemu_m7_command ${CONTOUR_QEMU_ARM} -M mps2-an500 -nographic -monitor none -serial none
  -semihosting-config enable=on,target=native -kernel)
if(CONTOUR_TIMEOUT)
  list(PREPEND qemu_command ${CONTOUR_TIMEOUT} 60)
  list(PREPEND qemu_m7_command ${CONTOUR_TIMEOUT} 60)
endif()
set(expect_script ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)

# contour_expect_test(NAME <test> EXIT <0|nonzero|N> OUTPUT <regex>... COMMAND <cmd>...)
# One CTest test that passes only if <cmd> exits as stated and prints every regex.
function(contour_expect_test)
  cmake_parse_arguments(PARSE_ARGV 0 arg "" "NAME;EXIT" "OUTPUT;COMMAND")
  add_test(NAME ${arg_NAME} COMMAND ${CMAKE_COMMAND}
    "-DCOMMAND=${arg_COMMAND}" "-DEXPECT_EXIT=${arg_EXIT}" "-DEXPECT_OUTPUT=${arg_OUTPUT}"
    -P ${expect_script})
  set_tests_properties(${arg_NAME} PROPERTIES TIMEOUT 300 LABELS firmware)
endfunction()

# What port_smoke prints on every target (the console's exact formatting).
set(console_float_line "console float 0x3f800000\\(1\\.000000\\) 0xbf000000\\(-0\\.500000\\) 0x00000000\\(0\\.000000\\) 0x80000000\\(-0\\.000000\\) 0x3eaaaaab\\(0\\.333333\\) 0x4996b438\\(1234567\\.000000\\) 0x7f800000\\(inf\\) 0xff800000\\(-inf\\) 0x7fc00000\\(nan\\)")
set(console_double_line "console double 0x3ff0000000000000 0xbfe0000000000000 0x3fd5555555555555 0x7ff0000000000000")

# --- 1. Images of the cortex-m4f preset, in QEMU ------------------------------------
if(CONTOUR_FIRMWARE_DIR AND CONTOUR_QEMU_ARM)
  set(images ${CONTOUR_FIRMWARE_DIR}/firmware)

  # Every value of the FK + Jacobian check against the host (tolerances: see the file).
  add_executable(fk_matches_host fk_matches_host.cpp)
  target_include_directories(fk_matches_host PRIVATE ${contour_SOURCE_DIR}/port/firmware/fk_check)
  target_link_libraries(fk_matches_host PRIVATE contour::contour contour_build_flags)
  add_test(NAME firmware_fk_matches_host
    COMMAND fk_matches_host --precision float ${images}/fk_check.elf ${qemu_command})
  set_tests_properties(firmware_fk_matches_host PROPERTIES TIMEOUT 120 LABELS firmware)

  # The feasibility check on the target refuses each case of feasibility_cases.hpp at
  # the sample, joint and check the host does.
  add_executable(feasibility_matches_host feasibility_matches_host.cpp)
  target_include_directories(feasibility_matches_host PRIVATE ${contour_SOURCE_DIR}/port/firmware/feasibility_check)
  target_link_libraries(feasibility_matches_host PRIVATE contour::contour contour_build_flags)
  add_test(NAME firmware_feasibility_matches_host
    COMMAND feasibility_matches_host ${images}/feasibility_check.elf ${qemu_command})
  set_tests_properties(firmware_feasibility_matches_host PROPERTIES TIMEOUT 120 LABELS firmware)

  # A contour read at run time: the target and the host refuse each bad file at the
  # same line and column, and each contour the arm cannot follow at the same sample.
  add_executable(contour_load_matches_host contour_load_matches_host.cpp)
  target_link_libraries(contour_load_matches_host PRIVATE contour_sim_host contour_build_flags)
  add_test(NAME firmware_contour_load_matches_host
    COMMAND contour_load_matches_host 1024 ${images}/contour_load.elf ${qemu_command})
  set_tests_properties(firmware_contour_load_matches_host PROPERTIES TIMEOUT 300 LABELS firmware)

  # Processor-in-the-loop: three passes of Newton-ILC on the astroid in QEMU against
  # the host contour_sim in float with the float plant, every index within 1 %.
  add_executable(pil_matches_host pil_matches_host.cpp)
  target_link_libraries(pil_matches_host PRIVATE contour_build_flags)
  add_test(NAME firmware_pil_matches_host
    COMMAND pil_matches_host ${contour_SOURCE_DIR}/port/pil/run_pil.sh ${images}/pil.elf
            $<TARGET_FILE:contour_sim> ${CMAKE_CURRENT_BINARY_DIR}/pil_compare)
  set_tests_properties(firmware_pil_matches_host PROPERTIES TIMEOUT 600 LABELS firmware COST 36)
  # The same for contours the pil_load image reads at run time (Case 2 as a file, one of
  # the test's own), and the contours it must refuse before anything moves, with the
  # image's default CONTOUR_PIL_LOAD_CAPACITY and CONTOUR_PIL_LOAD_TURNING
  # (port/firmware/pil_load_capacity.cmake), which its refusals of a longer file and of
  # one whose codes do not fit must name.
  include(${contour_SOURCE_DIR}/port/firmware/pil_load_capacity.cmake)
  add_test(NAME firmware_pil_load_matches_host
    COMMAND pil_matches_host --file ${contour_SOURCE_DIR}/port/pil/run_pil.sh ${images}/pil_load.elf
            $<TARGET_FILE:contour_sim> ${CMAKE_CURRENT_BINARY_DIR}/pil_load_compare ${contour_pil_load_capacity_default}
            ${contour_pil_load_turning_default})
  set_tests_properties(firmware_pil_load_matches_host PROPERTIES TIMEOUT 600 LABELS firmware COST 30)

  # The port: start-up, FPU, Eigen, and the console's exact formatting.
  contour_expect_test(NAME firmware_port_smoke EXIT 0
    OUTPUT "port_smoke: 9 passed, 0 failed"
           "console int 0 -1 2147483647 -2147483648"
           "console hex 0x00000000 0xdeadbeef"
           "${console_float_line}" "${console_double_line}"
    COMMAND ${qemu_command} ${images}/port_smoke.elf)

  # --- 1b. Images of the cortex-m7 preset (double), in QEMU -M mps2-an500 ------------
  if(CONTOUR_FIRMWARE_M7_DIR)
    set(images_m7 ${CONTOUR_FIRMWARE_M7_DIR}/firmware)
    contour_expect_test(NAME firmware_m7_port_smoke EXIT 0
      OUTPUT "port_smoke: 9 passed, 0 failed" "${console_float_line}" "${console_double_line}"
      COMMAND ${qemu_m7_command} ${images_m7}/port_smoke.elf)
    # The same configurations in double, against the host in double (1e-14).
    add_test(NAME firmware_m7_fk_matches_host
      COMMAND fk_matches_host --precision double ${images_m7}/fk_check.elf ${qemu_m7_command})
    set_tests_properties(firmware_m7_fk_matches_host PROPERTIES TIMEOUT 120 LABELS firmware)
    # Three passes of Newton-ILC on each paper case, the image in double against the host
    # all in double, every index within 0.1 %; one test a case, so they run in parallel.
    foreach(case_name astroid ellipse)
      add_test(NAME firmware_m7_pil_matches_host_${case_name}
        COMMAND pil_matches_host --target cortex-m7 --case ${case_name} ${contour_SOURCE_DIR}/port/pil/run_pil.sh
                ${images_m7}/pil.elf $<TARGET_FILE:contour_sim> ${CMAKE_CURRENT_BINARY_DIR}/pil_m7_compare)
      set_tests_properties(firmware_m7_pil_matches_host_${case_name} PROPERTIES TIMEOUT 600 LABELS firmware)
    endforeach()
    set_tests_properties(firmware_m7_pil_matches_host_astroid PROPERTIES COST 27)
    set_tests_properties(firmware_m7_pil_matches_host_ellipse PROPERTIES COST 60)
  endif()
elseif(CONTOUR_FIRMWARE_DIR)
  message(WARNING "qemu-system-arm not found: the firmware images are not run")
endif()

# --- 2. Probes: a throw-away cross build of probes/ ---------------------------------
if(NOT CONTOUR_ARM_GXX)
  message(STATUS "arm-none-eabi-g++ not found: no firmware link or fault probes")
  return()
endif()

# contour_probe_configure(<fixture> <build folder> <toolchain>): the test that
# configures probes/ for one target, the fixture its probe builds require.
function(contour_probe_configure fixture build toolchain)
  add_test(NAME ${fixture}_configure COMMAND ${CMAKE_COMMAND}
    -S ${CMAKE_CURRENT_SOURCE_DIR}/probes -B ${build} -G ${CMAKE_GENERATOR}
    --toolchain ${contour_SOURCE_DIR}/toolchains/${toolchain}
    -DCMAKE_BUILD_TYPE=Release -DCONTOUR_SOURCE_DIR=${contour_SOURCE_DIR}
    -DCONTOUR_WARNINGS_AS_ERRORS=ON -DCONTOUR_ASSERTIONS=OFF)
  set_tests_properties(${fixture}_configure PROPERTIES
    FIXTURES_SETUP ${fixture} LABELS firmware TIMEOUT 300)
endfunction()

set(probe_build ${CMAKE_CURRENT_BINARY_DIR}/probes)
contour_probe_configure(firmware_probes ${probe_build} arm-none-eabi-cortex-m4f.cmake)

# contour_probe_test(NAME <test> TARGET <probe> EXIT ... OUTPUT ... [RUN]
#                    [BUILD <folder> FIXTURE <fixture> QEMU <command>...])
# Builds one probe of probes/ (in the Cortex-M4F's probe folder unless BUILD, FIXTURE
# and QEMU name another target's); with RUN the build must succeed and the image is then
# run in QEMU, and EXIT/OUTPUT are about the run.
function(contour_probe_test)
  cmake_parse_arguments(PARSE_ARGV 0 arg "RUN" "NAME;TARGET;EXIT;BUILD;FIXTURE" "OUTPUT;QEMU")
  if(NOT arg_BUILD)
    set(arg_BUILD ${probe_build})
    set(arg_FIXTURE firmware_probes)
    set(arg_QEMU ${qemu_command})
  endif()
  set(build ${CMAKE_COMMAND} --build ${arg_BUILD} --target ${arg_TARGET})
  if(arg_RUN)
    add_test(NAME ${arg_NAME}_build COMMAND ${build})
    set_tests_properties(${arg_NAME}_build PROPERTIES FIXTURES_REQUIRED ${arg_FIXTURE}
      FIXTURES_SETUP ${arg_NAME} RESOURCE_LOCK ${arg_FIXTURE}_build LABELS firmware)
    contour_expect_test(NAME ${arg_NAME} EXIT ${arg_EXIT} OUTPUT ${arg_OUTPUT}
      COMMAND ${arg_QEMU} ${arg_BUILD}/firmware/${arg_TARGET}.elf)
    set_tests_properties(${arg_NAME} PROPERTIES FIXTURES_REQUIRED ${arg_NAME})
  else()
    contour_expect_test(NAME ${arg_NAME} EXIT ${arg_EXIT} OUTPUT ${arg_OUTPUT} COMMAND ${build})
    # The probes share one build folder: one build at a time.
    set_tests_properties(${arg_NAME} PROPERTIES FIXTURES_REQUIRED ${arg_FIXTURE}
      RESOURCE_LOCK ${arg_FIXTURE}_build)
  endif()
endfunction()

# The link audit: the control links; each forbidden use fails on its __wrap_ symbol. On
# both targets (the Cortex-M7's probes in a cross configure of their own).
set(link_targets "firmware:${probe_build}:firmware_probes")
if(CONTOUR_FIRMWARE_M7_DIR)
  set(probe_m7_build ${CMAKE_CURRENT_BINARY_DIR}/probes_m7)
  contour_probe_configure(firmware_m7_probes ${probe_m7_build} arm-none-eabi-cortex-m7.cmake)
  list(APPEND link_targets "firmware_m7:${probe_m7_build}:firmware_m7_probes")
endif()
foreach(link_target IN LISTS link_targets)
  string(REPLACE ":" ";" parts ${link_target})
  list(GET parts 0 prefix)
  list(GET parts 1 folder)
  list(GET parts 2 fixture)
  contour_probe_test(NAME ${prefix}_link_control TARGET link_probe_control EXIT 0
    OUTPUT "Built target link_probe_control" BUILD ${folder} FIXTURE ${fixture})
  foreach(probe_symbol
      "malloc:__wrap_malloc"
      "new:__wrap__Znwj"
      "virtual_destructor:__wrap__ZdlPvj"
      "throw:__wrap___cxa_allocate_exception"
      "printf:__wrap__malloc_r")
    string(REPLACE ":" ";" pair ${probe_symbol})
    list(GET pair 0 probe)
    list(GET pair 1 symbol)
    contour_probe_test(NAME ${prefix}_link_rejects_${probe} TARGET link_probe_${probe} EXIT nonzero
      OUTPUT "undefined reference to .${symbol}'" BUILD ${folder} FIXTURE ${fixture})
  endforeach()
endforeach()

# The memory budget: the linker script's ASSERTs refuse an image that does not fit.
contour_probe_test(NAME firmware_memory_rejects_ram_overflow TARGET memory_probe_ram_overflow
  EXIT nonzero OUTPUT "stack \\+ \\.data \\+ \\.bss do not fit in the 128 KB of SRAM")
contour_probe_test(NAME firmware_memory_rejects_flash_overflow TARGET memory_probe_flash_overflow
  EXIT nonzero OUTPUT "do not fit in the 1 MB of flash")

# Faults end the run with a report and 128 + the exception number.
if(CONTOUR_QEMU_ARM)
  contour_probe_test(NAME firmware_fault_bus_fault TARGET fault_probe_bus_fault RUN EXIT 133
    OUTPUT "FAULT BusFault .* bfar=0x10000000 pc=0x")
  # The MPU's stack guard (the stack's lowest 32 bytes, cortex_m/startup.cpp) stops the
  # overflow at its first write below the stack: MemManage at 0x2000001f.
  contour_probe_test(NAME firmware_fault_stack_overflow TARGET fault_probe_stack_overflow RUN
    EXIT 132 OUTPUT "FAULT MemManage .*mmfar=0x2000001f .*stack frame outside RAM")
  contour_probe_test(NAME firmware_fault_at_out_of_range TARGET fault_probe_at_out_of_range RUN
    EXIT 134 OUTPUT "ABORT")
endif()

# The same on the Cortex-M7: its budgets (512 KB AXI SRAM, 2 MB flash), a bus fault at an
# address the AN500 leaves unmapped, the stack overflow (below its RAM the emulated board
# has an unimplemented device, reads 0 and writes ignored: the MPU's stack guard is what
# faults), abort().
if(CONTOUR_FIRMWARE_M7_DIR)
  set(m7 BUILD ${probe_m7_build} FIXTURE firmware_m7_probes QEMU ${qemu_m7_command})
  contour_probe_test(NAME firmware_m7_memory_rejects_ram_overflow TARGET memory_probe_ram_overflow
    EXIT nonzero OUTPUT "stack \\+ \\.data \\+ \\.bss do not fit in the 512 KB of AXI SRAM" ${m7})
  contour_probe_test(NAME firmware_m7_memory_rejects_flash_overflow TARGET memory_probe_flash_overflow
    EXIT nonzero OUTPUT "do not fit in the 2 MB of flash" ${m7})
  if(CONTOUR_QEMU_ARM)
    contour_probe_test(NAME firmware_m7_fault_bus_fault TARGET fault_probe_bus_fault RUN EXIT 133
      OUTPUT "FAULT BusFault .* bfar=0x70000000 pc=0x" ${m7})
    contour_probe_test(NAME firmware_m7_fault_stack_overflow TARGET fault_probe_stack_overflow RUN
      EXIT 132 OUTPUT "FAULT MemManage .*mmfar=0x2000001f .*stack frame outside RAM" ${m7})
    contour_probe_test(NAME firmware_m7_fault_at_out_of_range TARGET fault_probe_at_out_of_range RUN
      EXIT 134 OUTPUT "ABORT" ${m7})
  endif()
endif()

# --- 3. The static-memory audit (port/audit/audit.py, issue 6): tests in audit/ --------
add_subdirectory(audit)
