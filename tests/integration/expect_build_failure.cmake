# cmake -DBINARY_DIR=... -DTARGET=... -DEXPECT=<regex> [-DSHOULD_FAIL=ON|OFF] -P expect_build_failure.cmake
#
# Builds one target of the build tree. With SHOULD_FAIL (the default) the
# build must fail AND its output must match EXPECT (the static_assert text),
# so a build that fails for another reason does not pass. With SHOULD_FAIL=OFF
# the build must succeed (the control).
if(NOT DEFINED SHOULD_FAIL)
  set(SHOULD_FAIL ON)
endif()
execute_process(
  COMMAND ${CMAKE_COMMAND} --build ${BINARY_DIR} --target ${TARGET}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(SHOULD_FAIL)
  if(rc EQUAL 0)
    message(FATAL_ERROR "target ${TARGET} compiled, but it must not:\n${out}")
  endif()
  if(NOT out MATCHES "${EXPECT}")
    message(FATAL_ERROR "target ${TARGET} failed to build, but without the expected diagnostic '${EXPECT}':\n${out}")
  endif()
  message(STATUS "target ${TARGET} failed to compile with the expected diagnostic '${EXPECT}'")
else()
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "control target ${TARGET} did not build:\n${out}")
  endif()
  message(STATUS "control target ${TARGET} built")
endif()
