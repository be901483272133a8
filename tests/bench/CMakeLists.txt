# Benchmarks (Google Benchmark): one executable bench_<name> per
# tests/bench/<name>_bench.cpp, built with the tests but not registered with
# ctest. Run them by hand, e.g. build/bin/bench_kalman --benchmark_min_time=0.05
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(file ${bench_sources})
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "_bench$" "" name ${stem})
  add_executable(bench_${name} ${file})
  target_link_libraries(bench_${name} PRIVATE delaylab::core benchmark::benchmark)
  target_include_directories(bench_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)
  delaylab_use_pch(bench_${name} test)
  target_compile_definitions(bench_${name} PRIVATE
    DELAYLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DELAYLAB_PLUGIN_DIR="${DELAYLAB_PLUGIN_OUTPUT_DIR}")
  add_dependencies(bench_${name} delaylab_all_plugins)
  delaylab_warnings(bench_${name})
endforeach()

# A benchmark that needs more libraries gets its own block here.
if(TARGET bench_plot)
  target_link_libraries(bench_plot PRIVATE delaylab_reports)
endif()
# The whole command, as a process (what a user times): the CLI and what it loads.
if(TARGET bench_command)
  target_compile_definitions(bench_command PRIVATE DELAYLAB_CLI="$<TARGET_FILE:delaylab>")
  add_dependencies(bench_command delaylab delaylab_report)
endif()
# W1's fused loop as a process of its own (issue 29's whole-process yardstick).
add_executable(w1_fused w1_fused.cpp)
target_link_libraries(w1_fused PRIVATE delaylab::plugin_api)
delaylab_warnings(w1_fused)
