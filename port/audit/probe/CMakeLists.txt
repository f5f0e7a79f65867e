# The slope probes of the static-memory audit (port/audit/audit.py), built by a
# throw-away cross configure: two images that differ only in the number of learning
# samples they hold, N_lo and N_hi. It adds the real project, so the probes are built
# with exactly the toolchain, port and contour_add_firmware() of the audited preset.
#
#   audit_probe_<N>  main.cpp here, -DCONTOUR_AUDIT_CAPACITY=N, N in CONTOUR_AUDIT_CAPACITIES
#   audit_pil_<N>    a copy of the `pil` image (port/firmware/pil/) with
#                    -DCONTOUR_PIL_CAPACITY=N, when the project defines that target
#   audit_pil_load_<N>  a copy of the `pil_load` image (the pil's passes on a contour
#                    read at run time) with -DCONTOUR_PIL_CAPACITY=N: what such a contour
#                    costs in RAM (task reference, q_d, S and log), when the project defines it
#   audit_heap_probe an object with heap references, for the checker's own test
#                    (only with -DCONTOUR_AUDIT_HEAP_PROBE=<source>)
#
# ${CMAKE_BINARY_DIR}/audit_probes.txt lists them for audit.py: "<kind> <N> <target>".
cmake_minimum_required(VERSION 3.22)
project(contour_audit_probes LANGUAGES CXX)

set(CONTOUR_SOURCE_DIR "" CACHE PATH "Root of the contour source tree")
set(CONTOUR_AUDIT_CAPACITIES "256;512" CACHE STRING "The two sample capacities of the slope probes")
set(CONTOUR_AUDIT_HEAP_PROBE "" CACHE FILEPATH "Source of the heap-reference object (checker self-test)")
if(NOT CMAKE_CROSSCOMPILING OR NOT EXISTS ${CONTOUR_SOURCE_DIR}/port/CMakeLists.txt)
  message(FATAL_ERROR "configure with a toolchain of toolchains/ (cortex-m4f, cortex-m7) and -DCONTOUR_SOURCE_DIR=<root>")
endif()
add_subdirectory(${CONTOUR_SOURCE_DIR} contour)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# The sources of `target` as absolute paths.
function(absolute_sources target out)
  get_target_property(dir ${target} SOURCE_DIR)
  get_target_property(listed ${target} SOURCES)
  set(result)
  foreach(src IN LISTS listed)
    if(NOT IS_ABSOLUTE ${src})
      set(src ${dir}/${src})
    endif()
    list(APPEND result ${src})
  endforeach()
  set(${out} ${result} PARENT_SCOPE)
endfunction()

# The libraries `target` links beyond what contour_add_firmware() gives every image.
function(extra_libraries target out)
  get_target_property(listed ${target} LINK_LIBRARIES)
  set(result)
  foreach(l IN LISTS listed)
    if(NOT l MATCHES "^(contour_port|contour::contour|contour_build_flags)$")
      list(APPEND result ${l})
    endif()
  endforeach()
  set(${out} ${result} PARENT_SCOPE)
endfunction()

# A copy of `target` named `name` that holds `n` samples: its sources, include folders,
# definitions (`key`=... replaced by `key`=n), options, libraries and stack size.
function(capacity_copy target key n name)
  absolute_sources(${target} sources)
  extra_libraries(${target} libraries)
  get_target_property(definitions ${target} COMPILE_DEFINITIONS)
  get_target_property(includes ${target} INCLUDE_DIRECTORIES)
  get_target_property(options ${target} COMPILE_OPTIONS)
  get_target_property(target_link_options ${target} LINK_OPTIONS)
  set(kept)
  foreach(d IN LISTS definitions)
    if(NOT d MATCHES "^${key}")
      list(APPEND kept ${d})
    endif()
  endforeach()
  set(stack_size 8192)
  set(link_options)
  foreach(o IN LISTS target_link_options)
    if(o MATCHES "__stack_size=([0-9]+)")
      set(stack_size ${CMAKE_MATCH_1})
    elseif(NOT o MATCHES "^-Wl,-Map=")
      list(APPEND link_options ${o})
    endif()
  endforeach()
  contour_add_firmware(${name} SOURCES ${sources} STACK_SIZE ${stack_size} LIBRARIES ${libraries})
  # Sources generated for the image (the pil's tables, target pil_tables) are made before
  # the copy compiles; the image itself is not built here.
  if(TARGET ${target}_tables)
    add_dependencies(${name} ${target}_tables)
  endif()
  target_compile_definitions(${name} PRIVATE ${kept} ${key}=${n})
  if(includes)
    target_include_directories(${name} PRIVATE ${includes})
  endif()
  if(options)
    target_compile_options(${name} PRIVATE ${options})
  endif()
  if(link_options)
    target_link_options(${name} PRIVATE ${link_options})
  endif()
endfunction()

set(manifest "")
foreach(n IN LISTS CONTOUR_AUDIT_CAPACITIES)
  contour_add_firmware(audit_probe_${n} SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  target_compile_definitions(audit_probe_${n} PRIVATE CONTOUR_AUDIT_CAPACITY=${n})
  string(APPEND manifest "probe ${n} audit_probe_${n}\n")
endforeach()

# The pil image, twice, with only its capacity changed (capacity_copy).
if(TARGET pil)
  absolute_sources(pil sources)
  # Its capacity: a definition on the target, else a #define in one of its sources.
  set(pil_capacity "")
  get_target_property(pil_definitions pil COMPILE_DEFINITIONS)
  if(NOT pil_definitions)
    set(pil_definitions)
  endif()
  foreach(d IN LISTS pil_definitions)
    if(d MATCHES "^CONTOUR_PIL_CAPACITY=([0-9]+)$")
      set(pil_capacity ${CMAKE_MATCH_1})
    endif()
  endforeach()
  if(NOT pil_capacity)
    foreach(src IN LISTS sources)
      get_filename_component(src_dir ${src} DIRECTORY)
      file(GLOB headers ${src_dir}/*.hpp ${src_dir}/*.h)
      foreach(file IN LISTS src headers)
        if(EXISTS ${file} AND NOT pil_capacity)
          file(STRINGS ${file} lines REGEX "define[ \t]+CONTOUR_PIL_CAPACITY[ \t]+[0-9]+")
          if(lines)
            list(GET lines 0 line)
            string(REGEX MATCH "CONTOUR_PIL_CAPACITY[ \t]+([0-9]+)" unused "${line}")
            set(pil_capacity ${CMAKE_MATCH_1})
          endif()
        endif()
      endforeach()
    endforeach()
  endif()
  if(NOT pil_capacity)
    set(pil_capacity 1024)
  endif()
  # Below the image's own capacity first (its RAM fits for sure), then above it (for an
  # image that static_asserts a minimum capacity); audit.py uses the first pair that links.
  math(EXPR lo1 "${pil_capacity} - 128")
  math(EXPR hi2 "${pil_capacity} + 64")
  set(pil_pairs "${lo1}:${pil_capacity}" "${pil_capacity}:${hi2}")

  set(pil_built)
  foreach(pair IN LISTS pil_pairs)
    string(REPLACE ":" ";" pair ${pair})
    foreach(n IN LISTS pair)
      if(n IN_LIST pil_built)
        continue()
      endif()
      list(APPEND pil_built ${n})
      capacity_copy(pil CONTOUR_PIL_CAPACITY ${n} audit_pil_${n})
    endforeach()
    list(GET pair 0 lo)
    list(GET pair 1 hi)
    string(APPEND manifest "pil ${lo}:${hi} audit_pil_${lo} audit_pil_${hi}\n")
  endforeach()
endif()

# The pil_load image at its capacity and 256 samples fewer: the RAM of a contour learned
# at run time (its task reference, S and the log), a sample, and its fixed RAM.
if(TARGET pil_load AND CONTOUR_PIL_LOAD_CAPACITY GREATER 256)
  math(EXPR load_lo "${CONTOUR_PIL_LOAD_CAPACITY} - 256")
  foreach(n ${load_lo} ${CONTOUR_PIL_LOAD_CAPACITY})
    capacity_copy(pil_load CONTOUR_PIL_CAPACITY ${n} audit_pil_load_${n})
  endforeach()
  string(APPEND manifest
    "load ${load_lo}:${CONTOUR_PIL_LOAD_CAPACITY} audit_pil_load_${load_lo} audit_pil_load_${CONTOUR_PIL_LOAD_CAPACITY}\n")
  # And the first of them (256 samples fewer, so that its RAM fits) with the codes of 256
  # turning samples more: the RAM of a sample whose orientation varies, beyond one of
  # constant orientation.
  math(EXPR turning_hi "${CONTOUR_PIL_LOAD_TURNING} + 256")
  if(turning_hi LESS_EQUAL load_lo)
    capacity_copy(audit_pil_load_${load_lo} CONTOUR_PIL_LOAD_TURNING ${turning_hi} audit_pil_load_turning_${turning_hi})
    string(APPEND manifest
      "turning ${CONTOUR_PIL_LOAD_TURNING}:${turning_hi} audit_pil_load_${load_lo} audit_pil_load_turning_${turning_hi}\n")
  endif()
endif()

if(CONTOUR_AUDIT_HEAP_PROBE)
  add_library(audit_heap_probe OBJECT ${CONTOUR_AUDIT_HEAP_PROBE})
  target_link_libraries(audit_heap_probe PRIVATE contour_build_flags)
  string(APPEND manifest "heap 0 audit_heap_probe\n")
endif()

file(WRITE ${CMAKE_BINARY_DIR}/audit_probes.txt "${manifest}")
