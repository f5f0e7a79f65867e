# Runs one command and checks how it ended, for tests that must fail in a specific
# way (a link that must be refused, an image that must fault):
#
#   cmake -DCOMMAND=<cmd;args> -DEXPECT_EXIT=<0|nonzero|N> [-DEXPECT_OUTPUT=<regex;...>]
#         [-DTIMEOUT=<seconds>] -P expect.cmake
#
# Passes only if the exit code matches AND every regex matches the combined stdout and
# stderr, so a command that fails for another reason (a compile error, a missing
# tool, a timeout) does not pass.
if(NOT DEFINED TIMEOUT)
  set(TIMEOUT 120)
endif()
execute_process(COMMAND ${COMMAND}
  RESULT_VARIABLE result
  OUTPUT_VARIABLE output
  ERROR_VARIABLE output
  TIMEOUT ${TIMEOUT})
message("${output}")
message("exit: ${result}")

set(problems "")
if(EXPECT_EXIT STREQUAL "nonzero")
  if(result STREQUAL "0" OR NOT result MATCHES "^[0-9]+$")
    list(APPEND problems "expected a non-zero exit code, got '${result}'")
  endif()
elseif(NOT result STREQUAL "${EXPECT_EXIT}")
  list(APPEND problems "expected exit code ${EXPECT_EXIT}, got '${result}'")
endif()
foreach(pattern IN LISTS EXPECT_OUTPUT)
  if(NOT output MATCHES "${pattern}")
    list(APPEND problems "output does not match '${pattern}'")
  endif()
endforeach()

if(problems)
  list(JOIN problems "\n  " text)
  message(FATAL_ERROR "expectation not met:\n  ${text}")
endif()
message("expectation met: exit ${EXPECT_EXIT}, ${EXPECT_OUTPUT}")
