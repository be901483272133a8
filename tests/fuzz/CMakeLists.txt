# The libFuzzer harnesses over the experiment path (experiment_fuzzer.cpp)
# and over the result store reader (store_fuzzer.cpp), and their replays.
# The harness is built with `cmake --preset fuzz` (clang, DELAYLAB_FUZZ=ON:
# everything instrumented for coverage, with ASan and UBSan, and the
# comparisons of the code that reads the input traced too); the replay in
# every build with tests, as the ctest entry that keeps each finding of the
# fuzzer (regressions/) and the corpus passing.

# The CLI's checking path (core/cli/common.cpp) and the report library's loader.
set(fuzz_cli_sources ${PROJECT_SOURCE_DIR}/core/cli/common.cpp ${PROJECT_SOURCE_DIR}/core/cli/report_library.cpp)
get_property(fuzz_plugin_targets GLOBAL PROPERTY DELAYLAB_PLUGIN_TARGETS)

function(delaylab_fuzz_target name)
  add_executable(${name} ${ARGN} experiment_fuzzer.cpp ${fuzz_cli_sources})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/core/cli ${PROJECT_SOURCE_DIR}/reports/assembly)
  target_link_libraries(${name} PRIVATE delaylab::core nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
  target_compile_definitions(${name} PRIVATE
    DELAYLAB_PLUGIN_DIR="${DELAYLAB_PLUGIN_OUTPUT_DIR}"
    DELAYLAB_BIN_TO_LIB="${DELAYLAB_BIN_TO_LIB}"
    DELAYLAB_REPORT_LIBRARY="$<TARGET_SONAME_FILE_NAME:delaylab_report>")
  add_dependencies(${name} delaylab_report ${fuzz_plugin_targets})
  delaylab_warnings(${name})
  delaylab_fuzz_compares(${name})
endfunction()

# fuzz_store_*: the store reader alone (core/src/host/grid/result_store.cpp)
function(delaylab_store_fuzz_target name)
  add_executable(${name} ${ARGN} store_fuzzer.cpp)
  target_link_libraries(${name} PRIVATE delaylab::core nlohmann_json::nlohmann_json)
  delaylab_warnings(${name})
  delaylab_fuzz_compares(${name})
endfunction()

if(DELAYLAB_FUZZ)
  delaylab_fuzz_target(fuzz_experiment)
  target_link_options(fuzz_experiment PRIVATE -fsanitize=fuzzer)
  delaylab_store_fuzz_target(fuzz_store)
  target_link_options(fuzz_store PRIVATE -fsanitize=fuzzer)
endif()

if(DELAYLAB_BUILD_TESTS)
  delaylab_fuzz_target(fuzz_replay replay.cpp)
  add_test(NAME "fuzz: the fuzzer's findings and its corpus pass the checks without an internal error"
    COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/regressions ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
  set_tests_properties("fuzz: the fuzzer's findings and its corpus pass the checks without an internal error"
    PROPERTIES LABELS "fuzz" ENVIRONMENT "DELAYLAB_PLUGIN_PATH=")
  delaylab_store_fuzz_target(fuzz_store_replay replay.cpp)
  add_test(NAME "fuzz: the store fuzzer's findings and its corpus of real stores are read or refused as damaged"
    COMMAND fuzz_store_replay ${CMAKE_CURRENT_SOURCE_DIR}/store_regressions ${CMAKE_CURRENT_SOURCE_DIR}/store_corpus)
  set_tests_properties("fuzz: the store fuzzer's findings and its corpus of real stores are read or refused as damaged"
    PROPERTIES LABELS "fuzz")
endif()
