cmake_minimum_required(VERSION 3.25)
project(delaylab VERSION 0.1.0 DESCRIPTION "Control of processes with noise and time delays" LANGUAGES CXX)

if(PROJECT_SOURCE_DIR STREQUAL PROJECT_BINARY_DIR)
  message(FATAL_ERROR "delaylab: in-source builds are not supported; use 'make' or 'cmake --preset release'.")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DELAYLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DELAYLAB_BUILD_TESTS "Build the test suite and benchmarks" ON)
option(DELAYLAB_BUILD_BENCH "Build the benchmarks (tests/bench) with the tests" ON)
option(DELAYLAB_FUZZ "Build the libFuzzer harness tests/fuzz (clang; everything instrumented, with ASan and UBSan)" OFF)
option(DELAYLAB_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(DELAYLAB_JEMALLOC "Link the delaylab command with jemalloc (core/cli/allocator.cpp)" ON)

include(GNUInstallDirs)
if(IS_ABSOLUTE "${CMAKE_INSTALL_BINDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_DATADIR}")
  message(FATAL_ERROR "delaylab: CMAKE_INSTALL_BINDIR, CMAKE_INSTALL_LIBDIR and CMAKE_INSTALL_DATADIR must be relative to the prefix")
endif()
# The build tree has the install tree's layout (bin/, lib/, lib/delaylab/plugins/),
# so that each target has one RUNPATH, relative to itself, in both (delaylab_runpath).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR})
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
# The one plugin folder of a build; the CLI finds it relative to itself (core/src/host/loading/loader.cpp).
set(DELAYLAB_PLUGIN_SUBDIR ${CMAKE_INSTALL_LIBDIR}/delaylab/plugins)
set(DELAYLAB_PLUGIN_OUTPUT_DIR ${PROJECT_BINARY_DIR}/${DELAYLAB_PLUGIN_SUBDIR})

if(DELAYLAB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DELAYLAB_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fsanitize-ignorelist=${CMAKE_SOURCE_DIR}/tests/tsan-ignore.txt)
  add_link_options(-fsanitize=thread)
endif()
if(DELAYLAB_FUZZ)
  # Coverage for the fuzzer in every library and plugin (the edges' counters,
  # indirect calls), and the sanitizers' checks. The fuzzer's view of each
  # comparison's operands (trace-cmp, what -fsanitize=fuzzer-no-link adds to
  # these) is kept to the code that reads the fuzzer's input:
  # delaylab_fuzz_compares() below. Everywhere, it is a call at every
  # comparison, and the test suite runs on this build: in the numerical
  # loops it made the tests 1.6 times slower (the margins test: 89 s with
  # it, 56 s without), for operands no input reaches directly.
  add_compile_options(-fsanitize=address,undefined -fsanitize-coverage=inline-8bit-counters,indirect-calls,pc-table
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# delaylab_fuzz_compares(target): in the fuzz build, the fuzzer sees the
# operands of the target's comparisons, so that it can write the values
# (keys, names, limits) the checks of an experiment file or a store compare
# against.
function(delaylab_fuzz_compares target)
  if(DELAYLAB_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize-coverage=trace-cmp)
  endif()
endfunction()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(TBB REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
# OpenCV's freetype module only for the test that the plots' text is drawn
# as it draws it (tests/unit/font_face_test.cpp); the reports use FreeType
# and HarfBuzz directly (reports/src/font_face.hpp says why).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc freetype)
find_package(Freetype 2.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HarfBuzz REQUIRED IMPORTED_TARGET harfbuzz>=2.6)
find_package(ZLIB 1.2.9 REQUIRED)  # the PNGs' deflate (reports/src/png.cpp)
find_package(PNG 1.6 REQUIRED)    # decoding PNGs in tests (tests/support/png_read.hpp)
find_package(SQLite3 3.31 REQUIRED)   # result stores (core/src/host/grid/result_store.hpp)
find_package(NLopt 2.7 REQUIRED CONFIG)  # `delaylab tune` (core/src/host/tune/)
include(cmake/delaylab_pch.cmake)

# Warnings are errors in our own code, set per target.
# -Wno-restrict: GCC 12 reports false positives inside libstdc++'s string
# concatenation (GCC bug 105329). Clang (the fuzz and tsan presets) does not
# know the GCC optimize pragmas of the Kalman kernels (kalman_filter.cpp),
# and would have the engine's branch-free `|` of two checks (engine.cpp) a `||`.
function(delaylab_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
    $<$<CXX_COMPILER_ID:Clang>:-Wno-unknown-pragmas> $<$<CXX_COMPILER_ID:Clang>:-Wno-bitwise-instead-of-logical>)
endfunction()

delaylab_pch_owners()

# delaylab_cold_sources(file...): code that runs once per command, whatever
# the grid (option parsing, file formats, messages, report assembly), is
# compiled at -O1 in Release builds: a quarter less compile time for those
# files, and nothing a grid's time depends on (docs/architecture.md, "Build").
function(delaylab_cold_sources)
  set_property(SOURCE ${ARGN} APPEND PROPERTY COMPILE_OPTIONS $<$<CONFIG:Release>:-O1>)
endfunction()

# delaylab_runpath(target [PATH]): what we install finds our libraries at PATH,
# an $ORIGIN-based folder, and nowhere else; without PATH, it needs none of
# ours. The RUNPATH is the same in the build tree (which has the install
# tree's layout) and installed, so CMake neither rewrites it at install nor
# pads the build tree's with ':' for that, and an empty entry, which the
# dynamic linker reads as the working folder, cannot arise.
# tests/integration/check_runpaths.sh checks both trees.
function(delaylab_runpath target)
  set_target_properties(${target} PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH "${ARGN}")
endfunction()
file(RELATIVE_PATH DELAYLAB_BIN_TO_LIB /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
# Targets not installed (tests, benchmarks, test plugins) keep CMake's build
# RUNPATH, relative to $ORIGIN too.
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)

add_subdirectory(reports)   # off-screen plotting; independent of core
add_subdirectory(core)      # the CLI links both
include(cmake/delaylab_plugin.cmake)
add_subdirectory(plugins)

# What running experiments needs (`make demo`, `make install`): the CLI
# (which brings the report library and the examples and docs beside it) and
# every plugin; not the tests or the benchmarks.
get_property(delaylab_plugin_targets GLOBAL PROPERTY DELAYLAB_PLUGIN_TARGETS)
add_custom_target(delaylab_tools DEPENDS delaylab delaylab_report ${delaylab_plugin_targets})

if(DELAYLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Package for out-of-tree plugin authors: find_package(delaylab CONFIG REQUIRED).
include(CMakePackageConfigHelpers)
set(DELAYLAB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/delaylab)
install(EXPORT delaylabTargets NAMESPACE delaylab:: DESTINATION ${DELAYLAB_CMAKE_DIR})
configure_package_config_file(cmake/delaylabConfig.cmake.in
  ${PROJECT_BINARY_DIR}/delaylabConfig.cmake INSTALL_DESTINATION ${DELAYLAB_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/delaylabConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/delaylabConfig.cmake ${PROJECT_BINARY_DIR}/delaylabConfigVersion.cmake
  cmake/delaylab_plugin.cmake DESTINATION ${DELAYLAB_CMAKE_DIR})
