# Test plugins for the unit tests (runner_test, restart_test): real plugin
# libraries that misbehave at run time (throwing/), or check how the host
# treats them (checking/). They are built into their own folder, never into
# the build's plugin folder, so no other user of the build sees them; a test
# loads them with PluginRegistry::discover({DELAYLAB_PLUGIN_DIR, DELAYLAB_TEST_PLUGIN_DIR})
# or passes --plugin-path DELAYLAB_TEST_PLUGIN_DIR to the CLI.
#
#   throwing/throw_at.cpp   disturbance test_throw_at: throws for the block holding `at`
#   throwing/nan_at.cpp     disturbance test_nan_at:   ξ(t) = NaN at sample `at`
#   throwing/bad_extra.cpp  predictor test_bad_extra:  extra signals (and ŷ) that turn NaN
#   throwing/nan_control.cpp controller test_nan_control: u(t) = NaN at sample `at`
#   throwing/throw_any.cpp  predictor test_throw_any:  throws an int, a C string or a
#                           std::exception from its constructor, restart or update
#   checking/many_states.cpp disturbance test_many_states: claims a linear realization
#                           of `states` states (the bound on the exact analysis)
#   conformance/wrong_realization.cpp predictor test_wrong_realization: a realization
#                           whose gain is off by 1e-7 (check-plugin's realization check FAILs)
#   conformance/wrong_lanes.cpp predictor test_wrong_lanes: lanes that reorder the
#                           scalar arithmetic (check-plugin's lanes check FAILs)
#   conformance/crash_on_nan.cpp controller test_crash_on_nan: SIGSEGV on a NaN y(t)
#                           (check-plugin's bad-inputs check FAILs; check-plugin does not crash)
#   conformance/unrepeatable.cpp disturbance test_unrepeatable: a shared counter, so
#                           check-plugin's determinism and restart checks FAIL
#   conformance/bad_default.cpp predictor test_bad_default: a default outside its range
#                           (check-plugin's parameters check FAILs)
#   conformance/needs_gain.cpp controller test_needs_gain: a required parameter without
#                           an example (check-plugin asks for it, exit 2)
#   checking/owner_thread.cpp disturbance test_owner_thread: counts instances
#                           destroyed on another thread than their builder's
set(DELAYLAB_TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test-plugins)
set(delaylab_test_plugin_targets "")
foreach(source throwing/throw_at throwing/nan_at throwing/bad_extra throwing/nan_control throwing/throw_any
       checking/owner_thread checking/many_states
       conformance/wrong_realization conformance/crash_on_nan conformance/unrepeatable
       conformance/bad_default conformance/needs_gain conformance/wrong_lanes)
  get_filename_component(case ${source} NAME)
  set(target delaylab_test_plugin_${case})
  add_library(${target} MODULE ${source}.cpp)
  target_link_libraries(${target} PRIVATE delaylab::plugin_api)
  set_target_properties(${target} PROPERTIES
    PREFIX "" OUTPUT_NAME "delaylab_test_${case}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    # $<0:> keeps multi-config generators from appending a per-config folder
    LIBRARY_OUTPUT_DIRECTORY ${DELAYLAB_TEST_PLUGIN_DIR}$<0:>)
  delaylab_warnings(${target})
  list(APPEND delaylab_test_plugin_targets ${target})
endforeach()
add_custom_target(delaylab_test_plugins DEPENDS ${delaylab_test_plugin_targets})
set(DELAYLAB_TEST_PLUGIN_DIR ${DELAYLAB_TEST_PLUGIN_DIR} PARENT_SCOPE)

# The unit tests that use these plugins (and the CLI) are defined after this
# folder is read; wire them up once tests/CMakeLists.txt is finished.
function(delaylab_wire_test_plugins)
  foreach(test test_runner test_expect test_report test_restart test_check_plugin)
    if(TARGET ${test})
      target_compile_definitions(${test} PRIVATE DELAYLAB_TEST_PLUGIN_DIR="${DELAYLAB_TEST_PLUGIN_DIR}")
      # these tests run the CLI: it must be built before they run
      add_dependencies(${test} delaylab_test_plugins delaylab)
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/.. CALL delaylab_wire_test_plugins)
