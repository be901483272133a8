// A real shared library that exports a near-miss of the descriptor symbol but
// not `delaylab_plugin_descriptor` itself: the loader must say the symbol is missing.
#include <boost/config.hpp>

extern "C" BOOST_SYMBOL_EXPORT int delaylab_plugin_descriptor_v0() { return 42; }
