find_package(Catch2 2 REQUIRED)
delaylab_pch_test_owner()  # cmake/delaylab_pch.cmake

# Tests load the build's plugins: build them first.
get_property(plugin_targets GLOBAL PROPERTY DELAYLAB_PLUGIN_TARGETS)
add_custom_target(delaylab_all_plugins DEPENDS ${plugin_targets})
include(Catch)

add_library(delaylab_catch_main STATIC catch_main.cpp)
target_link_libraries(delaylab_catch_main PUBLIC Catch2::Catch2)

# One executable per tests/unit/*_test.cpp file: test_<name>. Each test case
# becomes its own ctest entry.
function(delaylab_add_test_file file)
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${stem})
  add_executable(test_${name} ${file})
  target_link_libraries(test_${name} PRIVATE delaylab_catch_main delaylab::core ${ARGN})
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  add_dependencies(test_${name} delaylab_all_plugins)
  target_compile_definitions(test_${name} PRIVATE
    DELAYLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DELAYLAB_BINARY_DIR="${PROJECT_BINARY_DIR}"
    DELAYLAB_PLUGIN_DIR="${DELAYLAB_PLUGIN_OUTPUT_DIR}"
    DELAYLAB_CLI="$<TARGET_FILE:delaylab>")
  delaylab_warnings(test_${name})
  delaylab_use_pch(test_${name} test)
  # -w NoTests: a ctest entry whose name Catch's filter does not match (a
  # test name with ';' or '[' is split or merged on its way through CMake's
  # lists) fails, instead of passing with no test run
  catch_discover_tests(test_${name} TEST_PREFIX "${name}: " EXTRA_ARGS -w NoTests PROPERTIES LABELS unit)
endfunction()

add_subdirectory(plugins)
file(GLOB unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp)
foreach(file ${unit_tests})
  delaylab_add_test_file(${file})
endforeach()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
add_subdirectory(fuzz)
if(DELAYLAB_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# The plot and report tests decode PNGs with libpng (tests/support/png_read.hpp).
if(TARGET test_plot)
  target_link_libraries(test_plot PRIVATE delaylab_reports PNG::PNG TBB::tbb)  # TBB: the PNG bands on one thread and on two
  # the tick labels are internal to the library (reports/src/detail.hpp)
  target_include_directories(test_plot PRIVATE ${PROJECT_SOURCE_DIR}/reports/src)
endif()

# The plots' text against OpenCV's FreeType module, which draws it the same (reports/src/font_face.hpp).
if(TARGET test_font_face)
  target_link_libraries(test_font_face PRIVATE delaylab_reports opencv_freetype)
  target_include_directories(test_font_face PRIVATE ${PROJECT_SOURCE_DIR}/reports/src)
endif()

# The Riccati and Lyapunov tests compare with SLICOT (SB02OD, SB03MD) when
# libslicot is installed (scripts/deps.sh installs it).
find_library(DELAYLAB_SLICOT_LIBRARY NAMES slicot)
foreach(t test_riccati test_exact)
  if(TARGET ${t} AND DELAYLAB_SLICOT_LIBRARY)
    target_link_libraries(${t} PRIVATE ${DELAYLAB_SLICOT_LIBRARY})
    target_compile_definitions(${t} PRIVATE DELAYLAB_HAVE_SLICOT=1)
  endif()
endforeach()

# The report tests decode the PNGs and check plot declarations in process.
if(TARGET test_report)
  target_link_libraries(test_report PRIVATE delaylab_report PNG::PNG)
endif()
# The figure tests decode PNGs and read the layout they carry (reports/include/delaylab/reports/plot.hpp).
foreach(t test_figures test_figure_fit)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE delaylab_reports PNG::PNG)
  endif()
endforeach()

# The paper's suite in reduced mode (fewer samples and replicates, the same
# claims): a change that breaks a result of the paper fails here.
add_test(NAME "paper: reduced suite of experiments/walgama1989"
  COMMAND delaylab suite ${PROJECT_SOURCE_DIR}/experiments/walgama1989 --reduced
          --out ${CMAKE_BINARY_DIR}/paper-reduced -q)
set_tests_properties("paper: reduced suite of experiments/walgama1989" PROPERTIES
  LABELS paper TIMEOUT 600 ENVIRONMENT "DELAYLAB_PLUGIN_PATH=" FIXTURES_SETUP paper_reduced)
# Every example experiment validates and runs.
file(GLOB example_experiments CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/experiments/examples/*.toml)
foreach(file ${example_experiments})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME "example: ${stem}" COMMAND delaylab run ${file} --out ${CMAKE_BINARY_DIR}/examples/${stem} -q)
  set_tests_properties("example: ${stem}" PROPERTIES LABELS example ENVIRONMENT "DELAYLAB_PLUGIN_PATH=")
endforeach()
# The process batch and the comparison studies run too (docs/studies.md); their claims gate CI.
file(GLOB study_experiments CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/experiments/batch/*.toml
     ${PROJECT_SOURCE_DIR}/experiments/studies/*.toml)
foreach(file ${study_experiments})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME "study: ${stem}" COMMAND delaylab run ${file} --reduced --out ${CMAKE_BINARY_DIR}/studies/${stem} -q)
  set_tests_properties("study: ${stem}" PROPERTIES LABELS study ENVIRONMENT "DELAYLAB_PLUGIN_PATH=")
endforeach()

# Every plugin of the build passes `delaylab check-plugin` (docs/plugin-guide.md,
# "Checking a plugin") as it stands, as a plugin author runs it: one test a
# plugin target, "check-plugin: NAME", so a plugin added to plugins/ is checked
# without a line here. A required parameter is built with its declared example
# (ParamDecl::example; one that has none fails its test with exit 2, naming
# it). Some are checked once more with other values given by --set: the noisy
# ones with their noise off or on, so that their realization is compared too
# (a disturbance with noise has no input to difference the noise away with),
# and the continuous forms away from their examples.
foreach(target ${plugin_targets})
  delaylab_check_plugin(${target})
endforeach()
foreach(variant "white;variance=0.0;mean=0.3" "arx;process_noise_variance=0.1;measurement_noise_variance=0.2"
                "fopdt;gain=-1.0;tau=-8.0;theta=3.0;ts=1.0" "kfp;mode=\"steady-state\";rw_over_rv=1.0"
                "tf;gain=0.5;num=[2.0, 1.0];den=[6.0, 5.0, 1.0];theta=1.3;ts=0.5" "arma;a=[-0.8];c=[0.3]")
  list(POP_FRONT variant target)
  if(TARGET ${target})
    string(JOIN " " words ${variant})
    delaylab_check_plugin(${target} TEST "check-plugin: ${target} with ${words}" SET ${variant})
  endif()
endforeach()
