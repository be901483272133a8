# Integration tests: the plugin loader against real (broken) plugin libraries,
# the compile-time checks of DELAYLAB_PLUGIN, the validation of experiment
# files and --set overrides through the CLI, the output folder under real
# signals and concurrent runs, and the out-of-tree plugin round trip through
# an installed delaylab.
#
#   ctest -L integration     everything here
#   ctest -L slow            the out-of-tree round trip only (install + configure + build)

# --------------------------------------------------------------------------
# Test plugins, gz-plugin style: each in its own folder under plugin_cases/,
# never in the build's plugin folder, so a test can point --plugin-path at
# exactly one of them.
set(DELAYLAB_ITEST_PLUGIN_CASES ${CMAKE_CURRENT_BINARY_DIR}/plugin_cases)
set(itest_plugin_targets "")

# delaylab_itest_plugin(CASE SOURCES src...): a MODULE library linking
# delaylab::plugin_api, built like delaylab_add_plugin() builds one (hidden
# visibility, delaylab_<case>.so) but into plugin_cases/<case>/.
function(delaylab_itest_plugin case)
  cmake_parse_arguments(ARG "" "" "SOURCES" ${ARGN})
  set(target itest_plugin_${case})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE delaylab::plugin_api)
  set_target_properties(${target} PROPERTIES
    PREFIX "" OUTPUT_NAME "delaylab_${case}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    # $<0:> keeps multi-config generators from appending a per-config folder
    LIBRARY_OUTPUT_DIRECTORY ${DELAYLAB_ITEST_PLUGIN_CASES}/${case}$<0:>)
  delaylab_warnings(${target})
  set(itest_plugin_targets ${itest_plugin_targets} ${target} PARENT_SCOPE)
endfunction()

delaylab_itest_plugin(no_symbol SOURCES plugins/no_symbol/no_symbol.cpp)
delaylab_itest_plugin(bad_magic SOURCES plugins/bad_magic/bad_magic.cpp)
delaylab_itest_plugin(bad_abi SOURCES plugins/bad_abi/bad_abi.cpp)
delaylab_itest_plugin(bad_fingerprint SOURCES plugins/bad_fingerprint/bad_fingerprint.cpp)
delaylab_itest_plugin(bad_descriptor_size SOURCES plugins/bad_descriptor_size/bad_descriptor_size.cpp)
delaylab_itest_plugin(duplicate_name SOURCES plugins/duplicate_name/duplicate_smith.cpp)
delaylab_itest_plugin(throwing_parameters SOURCES plugins/throwing_parameters/throwing_parameters.cpp)
delaylab_itest_plugin(partial_horizon SOURCES plugins/partial_horizon/partial_horizon.cpp)
# bad_declaration_N: one wrong declaration each (plugins/bad_declarations/bad_declarations.cpp)
foreach(defect RANGE 1 12)
  delaylab_itest_plugin(bad_declaration_${defect} SOURCES plugins/bad_declarations/bad_declarations.cpp)
  target_compile_definitions(itest_plugin_bad_declaration_${defect} PRIVATE DELAYLAB_ITEST_DEFECT=${defect})
endforeach()
# the worked example of docs/plugin-guide.md, built as the guide tells
delaylab_itest_plugin(smoothed SOURCES ${PROJECT_SOURCE_DIR}/docs/examples/smoothed/smoothed.cpp)
# the plugin guide's example passes the check the guide tells its reader to run
delaylab_check_plugin(itest_plugin_smoothed TEST "check-plugin: the plugin guide's example, smoothed")

# A library that is no plugin, whose constructor leaves a marker file: its
# code must never run when it lies in a plugin folder or the working folder.
# No dependencies of its own, so that it loads under any name.
add_library(itest_plugin_constructor_marker MODULE plugins/constructor_marker/constructor_marker.cpp)
set_target_properties(itest_plugin_constructor_marker PROPERTIES
  PREFIX "" OUTPUT_NAME "delaylab_constructor_marker"
  LIBRARY_OUTPUT_DIRECTORY ${DELAYLAB_ITEST_PLUGIN_CASES}/constructor_marker$<0:>)
delaylab_warnings(itest_plugin_constructor_marker)
list(APPEND itest_plugin_targets itest_plugin_constructor_marker)

# A text file named like a library, copied into its own folder at build time.
set(garbage_so ${DELAYLAB_ITEST_PLUGIN_CASES}/garbage/delaylab_garbage.so)
add_custom_command(OUTPUT ${garbage_so}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DELAYLAB_ITEST_PLUGIN_CASES}/garbage
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/plugins/garbage/not_a_library.txt ${garbage_so}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/plugins/garbage/not_a_library.txt
  COMMENT "itest: a text file posing as a plugin library")
add_custom_target(itest_plugin_garbage ALL DEPENDS ${garbage_so})
list(APPEND itest_plugin_targets itest_plugin_garbage)

# --------------------------------------------------------------------------
# Catch2 executables that drive the C++ API and the CLI of this build.
add_library(itest_cli_runner STATIC cli_runner.cpp)
target_link_libraries(itest_cli_runner PUBLIC Catch2::Catch2)
target_compile_definitions(itest_cli_runner PRIVATE
  DELAYLAB_CLI="$<TARGET_FILE:delaylab>"
  DELAYLAB_PLUGIN_DIR="${DELAYLAB_PLUGIN_OUTPUT_DIR}"
  DELAYLAB_ITEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  DELAYLAB_ITEST_PLUGIN_CASES="${DELAYLAB_ITEST_PLUGIN_CASES}"
  DELAYLAB_ITEST_SCRATCH_DIR="${CMAKE_CURRENT_BINARY_DIR}/scratch")
delaylab_warnings(itest_cli_runner)

function(delaylab_itest_executable name)
  add_executable(itest_${name} ${name}_test.cpp)
  target_link_libraries(itest_${name} PRIVATE delaylab_catch_main itest_cli_runner delaylab::core nlohmann_json::nlohmann_json)
  # the CLI, the built-in plugins and the test plugins must exist before the tests run
  add_dependencies(itest_${name} delaylab ${itest_plugin_targets})
  delaylab_warnings(itest_${name})
  delaylab_use_pch(itest_${name} test)
  catch_discover_tests(itest_${name} TEST_PREFIX "integration/" EXTRA_ARGS -w NoTests  # as tests/CMakeLists.txt says
    PROPERTIES LABELS integration ENVIRONMENT_MODIFICATION "DELAYLAB_PLUGIN_PATH=unset:")
endfunction()

delaylab_itest_executable(loader)
target_compile_definitions(itest_loader PRIVATE DELAYLAB_STRIP="${CMAKE_STRIP}")
delaylab_itest_executable(experiment)
delaylab_itest_executable(runpath)
target_compile_definitions(itest_runpath PRIVATE
  DELAYLAB_READELF="${CMAKE_READELF}"
  DELAYLAB_BUILD_BIN_DIR="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR}"
  DELAYLAB_BUILD_LIB_DIR="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
# it runs the CLI on an experiment with plots: the report library must exist
add_dependencies(itest_runpath delaylab_report)
delaylab_itest_executable(output)
delaylab_itest_executable(cli)
# `delaylab examples` reads the copy beside the program
add_dependencies(itest_cli delaylab_share)
delaylab_itest_executable(hostile)
delaylab_itest_executable(exact_cli)
delaylab_itest_executable(tune_cli)
add_dependencies(itest_tune_cli delaylab_report)  # tune draws its figures
delaylab_itest_executable(inputs)
# it runs grids whose reports are drawn: the report library must exist
add_dependencies(itest_inputs delaylab_report)
delaylab_itest_executable(cluster)
delaylab_itest_executable(store)
target_link_libraries(itest_store PRIVATE SQLite::SQLite3)  # it edits stores as a user with sqlite3 would
# --junit and summary.md, and `delaylab diff`: its JUnit files are read by Python's XML parser
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  delaylab_itest_executable(ci)
  target_compile_definitions(itest_ci PRIVATE DELAYLAB_PYTHON="${Python3_EXECUTABLE}")
  add_dependencies(itest_ci delaylab_report)
endif()
if(TARGET delaylab-mpi)  # the MPI case, where MPI was found
  add_dependencies(itest_cluster delaylab-mpi)
  target_compile_definitions(itest_cluster PRIVATE
    DELAYLAB_MPI_CLI="$<TARGET_FILE:delaylab-mpi>" DELAYLAB_MPIRUN="${MPIEXEC_EXECUTABLE}")
endif()

# The built-in plugins are loaded by these tests: make sure they are built first.
get_property(plugin_dirs DIRECTORY ${PROJECT_SOURCE_DIR}/plugins PROPERTY SUBDIRECTORIES)
foreach(dir ${plugin_dirs})
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  if(targets)
    add_dependencies(itest_loader ${targets})
    add_dependencies(itest_experiment ${targets})
    add_dependencies(itest_output ${targets})
    add_dependencies(itest_cli ${targets})
    add_dependencies(itest_inputs ${targets})
    add_dependencies(itest_cluster ${targets})
    add_dependencies(itest_store ${targets})
    if(TARGET itest_ci)
      add_dependencies(itest_ci ${targets})
    endif()
  endif()
endforeach()

# --------------------------------------------------------------------------
# No RUNPATH or RPATH that we build or install has an empty or relative entry
# (both are read against the working folder): every ELF file of the build's
# bin/ and lib/ and of the test plugins' folders, and of an installed tree.
add_test(NAME "integration/runpath: the build tree's are \$ORIGIN-based"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_runpaths.sh
    ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR} ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}
    ${DELAYLAB_ITEST_PLUGIN_CASES} ${DELAYLAB_TEST_PLUGIN_DIR})
add_test(NAME "integration/runpath: an installed tree's are \$ORIGIN-based"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_runpaths.sh --install ${PROJECT_BINARY_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/scratch/runpath_prefix .)
set_tests_properties("integration/runpath: the build tree's are \$ORIGIN-based"
  "integration/runpath: an installed tree's are \$ORIGIN-based" PROPERTIES LABELS integration)
# the install reads the whole build tree: not while a test builds in it
set_tests_properties("integration/runpath: an installed tree's are \$ORIGIN-based" PROPERTIES
  RESOURCE_LOCK delaylab_build_tree)

# --------------------------------------------------------------------------
# DELAYLAB_PLUGIN on a wrong class must not compile. Each case is an object
# library excluded from the build; its test builds it and expects the build
# to fail with the static_assert's text. The control (a correct class, same
# settings) must build.
function(delaylab_itest_compile name expect should_fail)
  add_library(itest_compile_${name} OBJECT EXCLUDE_FROM_ALL compile_fail/${name}.cpp)
  # what delaylab::plugin_api gives a plugin at compile time, without depending on
  # the library target: building this target must not rebuild anything else
  # while other tests use the build tree
  target_include_directories(itest_compile_${name} PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(itest_compile_${name} PRIVATE Eigen3::Eigen Boost::headers)
  delaylab_warnings(itest_compile_${name})
  add_test(NAME "integration/compile: ${name}"
    COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DTARGET=itest_compile_${name}
      "-DEXPECT=${expect}" -DSHOULD_FAIL=${should_fail}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_build_failure.cmake)
  # builds in the main build tree: one at a time, and not during the install of the round trip
  set_tests_properties("integration/compile: ${name}" PROPERTIES
    LABELS integration RESOURCE_LOCK delaylab_build_tree TIMEOUT 180)
endfunction()

delaylab_itest_compile(control_ok "" OFF)
delaylab_itest_compile(no_base "must derive from exactly one of delaylab::Plant" ON)
delaylab_itest_compile(two_bases "must derive from exactly one of delaylab::Plant" ON)
delaylab_itest_compile(no_build_context_ctor "needs a constructor taking \\(const delaylab::BuildContext&\\)" ON)

# --------------------------------------------------------------------------
# The out-of-tree round trip: install this build into a scratch prefix, build
# tests/integration/out_of_tree/ against it with find_package(delaylab), run
# the installed CLI with that plugin. Needs the whole build (it installs it);
# `make test` and `ctest` after a full build satisfy that.
add_test(NAME "integration/out_of_tree: plugin round trip"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree_roundtrip.sh
    ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/scratch/out_of_tree)
set_tests_properties("integration/out_of_tree: plugin round trip" PROPERTIES
  LABELS "integration;slow" TIMEOUT 300 RESOURCE_LOCK delaylab_build_tree
  ENVIRONMENT_MODIFICATION "DELAYLAB_PLUGIN_PATH=unset:;CMAKE_PREFIX_PATH=unset:")

# --------------------------------------------------------------------------
# The documentation stays true: generated pages current, shown sources
# verbatim, links resolve, no citation of a document outside the repository.
add_test(NAME "docs: plugins.md and the experiment-file tables are current"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.sh generated $<TARGET_FILE:delaylab> ${PROJECT_SOURCE_DIR})
add_test(NAME "docs: a source shown in a page is the file"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.sh sources ${PROJECT_SOURCE_DIR})
add_test(NAME "docs: links resolve and docs/README.md lists every page"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.sh links ${PROJECT_SOURCE_DIR})
add_test(NAME "docs: nothing cites a document outside the repository"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.sh references ${PROJECT_SOURCE_DIR})
add_test(NAME "docs: a measured time says it was measured, or that it is an estimate"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.sh figures ${PROJECT_SOURCE_DIR})
set_tests_properties("docs: plugins.md and the experiment-file tables are current"
  "docs: a source shown in a page is the file" "docs: links resolve and docs/README.md lists every page"
  "docs: nothing cites a document outside the repository"
  "docs: a measured time says it was measured, or that it is an estimate" PROPERTIES LABELS "docs;integration")

# The host's layering (docs/architecture.md, "Where each part lives"): the
# rooms' include folders make the build refuse most wrong includes; this
# refuses the rest (an include with a folder in it, a USES that breaks a
# stated rule, a file outside any room, core including the reports).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME "layering: each host room includes only what its rules allow"
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/layering_check.py ${PROJECT_SOURCE_DIR})
set_tests_properties("layering: each host room includes only what its rules allow" PROPERTIES LABELS "docs;integration")

# The README's code blocks, run in a scratch folder as a reader would (the
# tour, the grid, the out-of-tree plugin, which installs this build with
# `make install` into the scratch folder's $HOME/delaylab).
add_test(NAME "docs: the README's command blocks work and say what they do"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_blocks.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/scratch/readme)
set_tests_properties("docs: the README's command blocks work and say what they do" PROPERTIES
  LABELS "docs;integration;slow" TIMEOUT 600 RESOURCE_LOCK delaylab_build_tree SKIP_RETURN_CODE 77
  ENVIRONMENT_MODIFICATION "DELAYLAB_PLUGIN_PATH=unset:;CMAKE_PREFIX_PATH=unset:")

# Every CSV we write is RFC 4180: Python's csv module reads each one back into
# the header's number of columns — those of the reduced paper suite (the
# fixture of tests/CMakeLists.txt), and a grid whose coordinates and labels
# need quoting (a list-valued axis, labels with a comma and a double quote).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME "integration/csv: the reduced suite's CSV files read back by Python's csv"
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_csv.py ${CMAKE_BINARY_DIR}/paper-reduced)
  set_tests_properties("integration/csv: the reduced suite's CSV files read back by Python's csv" PROPERTIES
    LABELS integration FIXTURES_REQUIRED paper_reduced)
  add_test(NAME "integration/csv: list-valued axis and labels with a comma and a quote"
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_csv.py
      --run $<TARGET_FILE:delaylab> ${CMAKE_CURRENT_SOURCE_DIR}/experiments/csv_quoting.toml
            ${CMAKE_CURRENT_BINARY_DIR}/scratch/csv_quoting
      "--expect-field=SP, α = 1" "--expect-field=KFP \"steady\"" "--expect-field=[-0.9,0.01]")
  set_tests_properties("integration/csv: list-valued axis and labels with a comma and a quote" PROPERTIES
    LABELS integration ENVIRONMENT "DELAYLAB_PLUGIN_PATH=")
endif()

# --------------------------------------------------------------------------
# Hostile input, tallied (tests/hostile/hostile.py): malformed files, bad
# --set values, hostile options and mutated suite files against this build's
# CLI; none may crash, hang, leave partial output or get a wrong exit code.
if(Python3_Interpreter_FOUND)
  set(hostile_options "")
  if(DELAYLAB_SANITIZE OR DELAYLAB_FUZZ)
    set(hostile_options --sanitized)  # ASan's shadow memory needs more than the 4 GB address-space limit
  endif()
  add_test(NAME "hostile: written cases and 150 mutated suite files: no crash, hang, partial output or wrong exit"
    COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/hostile/hostile.py --delaylab $<TARGET_FILE:delaylab>
      --mutants 150 --seed 16 --quick --workers 2 --fail-on-bad ${hostile_options}
      --test-plugins ${DELAYLAB_TEST_PLUGIN_DIR})
  set_tests_properties("hostile: written cases and 150 mutated suite files: no crash, hang, partial output or wrong exit"
    PROPERTIES LABELS "integration;hostile" TIMEOUT 900 PROCESSORS 2)
endif()
