# Precompiled headers. Eigen, nlohmann/json and the standard library are
# most of what each of our files compiles: parsing Eigen/Core alone costs a
# file about 1.8 s, nlohmann/json 3 s, while the code of a plugin takes well
# under a second. So they are parsed once, into four precompiled headers
# that every file of a target below includes first:
#   api     Eigen/Core and the standard library: the plugin API
#   plugin  the same, for the in-tree plugins, which hide their symbols
#           (clang refuses a header built with another visibility)
#   host    the same as api and nlohmann/json: core, the CLI's commands,
#           the report assembly
#   test    the same and Catch2: the test executables (tests/)
# A header is precompiled with the flags of its users' kind of code: GCC and
# clang both refuse a library's (-fPIC) for an executable's (-fPIE), so the
# test header is built by an executable of its own, and the CLI's main()
# compiles without.
# On in every build but the tsan preset's. The fuzz preset's clang build
# has them too: CI builds that tree whole, and they take a quarter off its
# files' compile time. The tsan preset builds without
# (DELAYLAB_PCH=OFF), so that CI still sees a file that does not include
# what it uses (docs/architecture.md, "Build").
option(DELAYLAB_PCH "Precompile the headers every file includes" ON)

set(_delaylab_pch_api <Eigen/Core> <algorithm> <array> <cmath> <cstdint> <functional> <limits> <memory>
  <optional> <span> <stdexcept> <string> <string_view> <type_traits> <utility> <variant> <vector>)
set(_delaylab_pch_host ${_delaylab_pch_api} <nlohmann/json.hpp> <filesystem> <map> <set>)
set(_delaylab_pch_test ${_delaylab_pch_host} <catch2/catch.hpp>)

# _delaylab_pch_owner(name headers libraries): an empty object library that
# builds the header delaylab_pch_<name> from `headers`, with our warnings
# (-Wpedantic changes a predefined macro, which a header must match).
function(_delaylab_pch_owner name headers libraries)
  add_library(delaylab_pch_${name} OBJECT ${PROJECT_BINARY_DIR}/pch/empty.cpp)
  target_link_libraries(delaylab_pch_${name} PRIVATE ${libraries})
  target_precompile_headers(delaylab_pch_${name} PRIVATE ${headers})
  delaylab_warnings(delaylab_pch_${name})
endfunction()

# delaylab_pch_owners(): the three targets that build the libraries'
# headers. Call once, after find_package() of Eigen and json and the
# definition of delaylab_warnings().
function(delaylab_pch_owners)
  if(NOT DELAYLAB_PCH OR NOT CMAKE_CXX_COMPILER_ID MATCHES "^(GNU|Clang)$")
    return()
  endif()
  file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/pch/empty.cpp CONTENT "// the owner of a precompiled header\n")
  _delaylab_pch_owner(api "${_delaylab_pch_api}" Eigen3::Eigen)
  _delaylab_pch_owner(plugin "${_delaylab_pch_api}" Eigen3::Eigen)
  set_target_properties(delaylab_pch_plugin PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  _delaylab_pch_owner(host "${_delaylab_pch_host}" "Eigen3::Eigen;nlohmann_json::nlohmann_json")
endfunction()

# delaylab_pch_test_owner(): the tests' header, built by an executable of its
# own (tests/CMakeLists.txt calls it, after find_package(Catch2)).
function(delaylab_pch_test_owner)
  if(NOT TARGET delaylab_pch_host)
    return()
  endif()
  file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/pch/main.cpp CONTENT "int main() { return 0; }  // the owner of the tests' precompiled header\n")
  add_executable(delaylab_pch_test ${PROJECT_BINARY_DIR}/pch/main.cpp)
  target_link_libraries(delaylab_pch_test PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json Catch2::Catch2)
  target_precompile_headers(delaylab_pch_test PRIVATE ${_delaylab_pch_test})
  delaylab_warnings(delaylab_pch_test)
endfunction()

# delaylab_use_pch(target api|plugin|host|test): the target's files include that header first.
# From a precompiled header, GCC 12 no longer takes libstdc++'s code for a
# system header's (whose warnings it drops), and then reports its known false
# positives of -Wstringop-overflow and -Warray-bounds inside std::string
# (GCC bugs 105329, 105651) wherever one is inlined into our code (a string
# assigned from a literal, say). Those two are off for these targets with
# GCC; clang (the fuzz and tsan presets) keeps its own checks, and ASan
# checks the real thing.
function(delaylab_use_pch target which)
  if(TARGET delaylab_pch_${which})
    target_precompile_headers(${target} REUSE_FROM delaylab_pch_${which})
    target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow> $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  endif()
endfunction()
