// delaylab version and plugin ABI handshake.
//
// A plugin records, at its own compile time, the ABI version and a build
// fingerprint; the loader compares both with its own before it calls anything
// else in the library (Boost.DLL guarantees no ABI across compilers or
// switches, so we check what we can: compiler, standard library, language
// level, Eigen, and the layout of the types that cross the boundary).
#pragma once

#include <Eigen/Core>
#include <boost/config.hpp>
#include <cstdint>

// Marks types whose vtables and type info must be shared between the host and
// plugins (plugins are built with hidden visibility).
#define DELAYLAB_API BOOST_SYMBOL_VISIBLE

namespace delaylab {

inline constexpr const char* version_string = "0.1.0";

// Bump whenever a type in <delaylab/*.hpp> that crosses the plugin boundary
// changes layout or meaning (descriptor, interfaces, BuildContext, Params).
// 3: StateSimulation keeps its window as pointers (its inline step and the
// library's functions must agree on its layout).
// 4: PluginBase::do_linearity (linear realizations), Predictor's extra-signal
// labels, ParamDecl::symbol, ArxModel::ts.
// 5: LinearRealization::initial_covariance.
// 6: lanes (<delaylab/lanes.hpp>): Plant, Predictor and Controller's do_lanes.
// 7: Disturbance::do_lanes.
inline constexpr std::uint32_t plugin_abi_version = 7;

#define DELAYLAB_STR2(x) #x
#define DELAYLAB_STR(x) DELAYLAB_STR2(x)

// The build fingerprint: everything that must match between host and plugin
// beyond the ABI version. Evaluated in the plugin's and in the host's
// translation units, so each side sees its own compiler's values.
#if defined(__clang__)
#define DELAYLAB_COMPILER_ID "clang-" DELAYLAB_STR(__clang_major__) "." DELAYLAB_STR(__clang_minor__)
#elif defined(__GNUC__)
#define DELAYLAB_COMPILER_ID "gcc-" DELAYLAB_STR(__GNUC__) "." DELAYLAB_STR(__GNUC_MINOR__)
#else
#define DELAYLAB_COMPILER_ID "unknown-compiler"
#endif
#if defined(__GLIBCXX__)
#define DELAYLAB_STDLIB_ID "libstdc++-" DELAYLAB_STR(__GLIBCXX__) "-cxx11abi" DELAYLAB_STR(_GLIBCXX_USE_CXX11_ABI)
#elif defined(_LIBCPP_VERSION)
#define DELAYLAB_STDLIB_ID "libc++-" DELAYLAB_STR(_LIBCPP_VERSION)
#else
#define DELAYLAB_STDLIB_ID "unknown-stdlib"
#endif
#define DELAYLAB_BUILD_FINGERPRINT                                                      \
  DELAYLAB_COMPILER_ID ";" DELAYLAB_STDLIB_ID ";cplusplus-" DELAYLAB_STR(__cplusplus)   \
  ";eigen-" DELAYLAB_STR(EIGEN_WORLD_VERSION) "." DELAYLAB_STR(EIGEN_MAJOR_VERSION) "." \
  DELAYLAB_STR(EIGEN_MINOR_VERSION) ";ptr" DELAYLAB_STR(__SIZEOF_POINTER__)

}  // namespace delaylab
