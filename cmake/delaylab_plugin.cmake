# delaylab_add_plugin(NAME SOURCES src... [LIBRARIES lib...] [NO_INSTALL] [CHECK [CHECK_SET key=value...]])
# delaylab_check_plugin(NAME [TEST test-name] [SET key=value...])
#
# Builds one delaylab plugin as a shared library. The same function builds the
# in-tree plugins and a user's out-of-tree ones. The library exports exactly one
# symbol (the descriptor, from DELAYLAB_PLUGIN in <delaylab/plugin.hpp>); all else
# is hidden. In-tree it lands in the build's plugin folder, which the CLI searches
# without flags; out of tree it lands in the caller's build folder, to be found
# through DELAYLAB_PLUGIN_PATH or --plugin-path.
# delaylab loads only plugins built with the compiler (kind, major and minor
# version) it was built with; out of tree, compare with the one the installed
# package records (delaylabConfig.cmake) before anything is built.
function(_delaylab_check_compiler name)
  if(NOT DEFINED DELAYLAB_CXX_COMPILER_ID)
    return()  # in-tree: the same compiler by construction
  endif()
  string(REGEX MATCH "^[0-9]+\\.[0-9]+" want "${DELAYLAB_CXX_COMPILER_VERSION}")
  string(REGEX MATCH "^[0-9]+\\.[0-9]+" have "${CMAKE_CXX_COMPILER_VERSION}")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL DELAYLAB_CXX_COMPILER_ID OR NOT have STREQUAL want)
    message(FATAL_ERROR "delaylab_add_plugin(${name}): this project compiles with "
      "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} (${CMAKE_CXX_COMPILER}), but the delaylab "
      "package found in ${delaylab_DIR} was built with ${DELAYLAB_CXX_COMPILER_ID} "
      "${DELAYLAB_CXX_COMPILER_VERSION}, and delaylab refuses to load a plugin built with another "
      "compiler. Configure a new build folder with -DCMAKE_CXX_COMPILER=${DELAYLAB_CXX_COMPILER}.")
  endif()
endfunction()

function(delaylab_add_plugin name)
  cmake_parse_arguments(ARG "NO_INSTALL;CHECK" "" "SOURCES;LIBRARIES;CHECK_SET" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "delaylab_add_plugin(${name}): SOURCES is required")
  endif()
  _delaylab_check_compiler(${name})
  add_library(${name} MODULE ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE delaylab::plugin_api ${ARG_LIBRARIES})
  set_target_properties(${name} PROPERTIES
    PREFIX "" OUTPUT_NAME "delaylab_${name}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Wpedantic)
  if(TARGET delaylab_plugin_api AND DEFINED DELAYLAB_PLUGIN_OUTPUT_DIR)
    # in-tree: our warnings are errors, and the library goes to the build's
    # plugin folder, <libdir>/delaylab/plugins, as when installed
    delaylab_warnings(${name})
    delaylab_use_pch(${name} plugin)
    set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${DELAYLAB_PLUGIN_OUTPUT_DIR})
    delaylab_runpath(${name} "$ORIGIN/../..")
    set_property(GLOBAL APPEND PROPERTY DELAYLAB_PLUGIN_TARGETS ${name})
    if(NOT ARG_NO_INSTALL)
      install(TARGETS ${name} LIBRARY DESTINATION ${DELAYLAB_PLUGIN_SUBDIR})
    endif()
  endif()
  if(ARG_CHECK)
    delaylab_check_plugin(${name} SET ${ARG_CHECK_SET})
  endif()
endfunction()

# Registers a test (ctest) that runs `delaylab check-plugin` on the plugin
# target's library: its parameters, determinism, restart, its linear
# realization against its own run, NaN and huge inputs (docs/plugin-guide.md,
# "Checking a plugin"). SET passes --set key=value for required parameters or
# another context; TEST names the test (default "check-plugin: NAME"). The
# caller's project must call enable_testing() (or include(CTest)) first.
# In-tree the build's delaylab runs it; out of tree, the installed one
# (DELAYLAB_EXECUTABLE, set by the package).
function(delaylab_check_plugin name)
  cmake_parse_arguments(ARG "" "TEST" "SET" ${ARGN})
  if(NOT TARGET ${name})
    message(FATAL_ERROR "delaylab_check_plugin(${name}): no target ${name}; call delaylab_add_plugin(${name} ...) first")
  endif()
  if(TARGET delaylab)
    set(cli $<TARGET_FILE:delaylab>)
  elseif(DEFINED DELAYLAB_EXECUTABLE)
    set(cli ${DELAYLAB_EXECUTABLE})
  else()
    message(FATAL_ERROR "delaylab_check_plugin(${name}): no delaylab executable (DELAYLAB_EXECUTABLE is set by "
      "find_package(delaylab))")
  endif()
  if(NOT ARG_TEST)
    set(ARG_TEST "check-plugin: ${name}")
  endif()
  set(sets "")
  foreach(assignment IN LISTS ARG_SET)
    list(APPEND sets --set ${assignment})
  endforeach()
  add_test(NAME "${ARG_TEST}" COMMAND ${cli} check-plugin $<TARGET_FILE:${name}> ${sets})
endfunction()
