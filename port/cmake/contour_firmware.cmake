# contour_add_firmware(): one firmware image for the board's port, and the link-time
# audit that keeps the heap and exception support out of every image.

# Every reference to one of these symbols is renamed to __wrap_<symbol> by the linker
# (-Wl,--wrap), and no __wrap_ symbol is ever defined: any object that reaches for the
# heap or for exception support turns into "undefined reference to `__wrap_malloc'"
# (etc.) and the link fails. The wrap acts on references, so it catches a call from
# our code and a call from inside newlib or libstdc++ (printf -> _malloc_r) alike.
# Names are for arm-none-eabi, where size_t is `unsigned int` (mangled `j`).
set(CONTOUR_FIRMWARE_FORBIDDEN_SYMBOLS
  # C heap, including newlib's reentrant entry points and the break it grows.
  malloc free calloc realloc reallocf memalign aligned_alloc posix_memalign valloc pvalloc
  _malloc_r _free_r _calloc_r _realloc_r _memalign_r _sbrk _sbrk_r
  # operator new / new[] (plain, nothrow, aligned, aligned nothrow).
  _Znwj _Znaj _ZnwjRKSt9nothrow_t _ZnajRKSt9nothrow_t
  _ZnwjSt11align_val_t _ZnajSt11align_val_t
  _ZnwjSt11align_val_tRKSt9nothrow_t _ZnajSt11align_val_tRKSt9nothrow_t
  # operator delete / delete[] (plain, sized, nothrow, aligned, sized aligned). Note: a
  # class with a virtual destructor references sized delete from its deleting
  # destructor; give interfaces a protected non-virtual destructor instead.
  _ZdlPv _ZdaPv _ZdlPvj _ZdaPvj _ZdlPvRKSt9nothrow_t _ZdaPvRKSt9nothrow_t
  _ZdlPvSt11align_val_t _ZdaPvSt11align_val_t _ZdlPvjSt11align_val_t _ZdaPvjSt11align_val_t
  _ZdlPvSt11align_val_tRKSt9nothrow_t _ZdaPvSt11align_val_tRKSt9nothrow_t
  # Exception support: throwing, catching, and the unwinder behind them.
  __cxa_allocate_exception __cxa_free_exception __cxa_throw __cxa_rethrow
  __cxa_begin_catch __cxa_end_catch __cxa_call_unexpected __cxa_begin_cleanup
  __gxx_personality_v0 __aeabi_unwind_cpp_pr0 __aeabi_unwind_cpp_pr1 __aeabi_unwind_cpp_pr2
  _Unwind_RaiseException _Unwind_Resume _Unwind_Resume_or_Rethrow _Unwind_ForcedUnwind
  _Unwind_DeleteException _Unwind_Backtrace)

# The stack analysis of port/audit/audit.py reads, beside each object, the .su file of
# -fstack-usage and the .ci call graph of -fcallgraph-info=su. The toolchain file puts
# both in CMAKE_CXX_FLAGS_INIT; a build folder configured before that keeps its cached
# CMAKE_CXX_FLAGS, so the missing ones are added to the firmware targets here.
set(CONTOUR_FIRMWARE_ANALYSIS_FLAGS)
foreach(flag -fstack-usage -fcallgraph-info=su)
  if(NOT " ${CMAKE_CXX_FLAGS} " MATCHES " ${flag} ")
    list(APPEND CONTOUR_FIRMWARE_ANALYSIS_FLAGS ${flag})
  endif()
endforeach()
if(CONTOUR_FIRMWARE_ANALYSIS_FLAGS AND TARGET contour_port)
  target_compile_options(contour_port PRIVATE ${CONTOUR_FIRMWARE_ANALYSIS_FLAGS})
endif()

# contour_add_firmware(<name> SOURCES <file>... [STACK_SIZE <bytes>] [LIBRARIES <target>...])
#
# Builds <name>.elf and <name>.map in ${CMAKE_BINARY_DIR}/firmware, with the board's
# linker script, the port (start-up, faults, semihosting console), contour::contour
# and the project's warning flags; prints the memory use after the link. STACK_SIZE
# (default 8192) is the main stack, placed at the bottom of RAM.
function(contour_add_firmware name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "STACK_SIZE" "SOURCES;LIBRARIES")
  if(NOT arg_SOURCES)
    message(FATAL_ERROR "contour_add_firmware(${name}): SOURCES is required")
  endif()
  if(NOT arg_STACK_SIZE)
    set(arg_STACK_SIZE 8192)
  endif()
  set(out_dir ${CMAKE_BINARY_DIR}/firmware)

  add_executable(${name} ${arg_SOURCES})
  set_target_properties(${name} PROPERTIES
    SUFFIX .elf
    RUNTIME_OUTPUT_DIRECTORY ${out_dir}
    ADDITIONAL_CLEAN_FILES ${out_dir}/${name}.map)
  target_link_libraries(${name} PRIVATE
    contour_port contour::contour contour_build_flags ${arg_LIBRARIES})
  target_compile_options(${name} PRIVATE ${CONTOUR_FIRMWARE_ANALYSIS_FLAGS})
  target_link_options(${name} PRIVATE
    -Wl,-Map=${out_dir}/${name}.map
    -Wl,--defsym=__stack_size=${arg_STACK_SIZE})
  # ld already printed FLASH and RAM use (--print-memory-usage); add the section split.
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_SIZE} --format=berkeley $<TARGET_FILE:${name}>
    VERBATIM)
endfunction()
