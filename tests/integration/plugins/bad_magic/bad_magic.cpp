// A library that exports a function named `delaylab_plugin_descriptor` which
// does not return a delaylab descriptor (wrong magic number).
#include <delaylab/plugin.hpp>

extern "C" BOOST_SYMBOL_EXPORT const delaylab::PluginDescriptor* delaylab_plugin_descriptor() {
  static const delaylab::PluginDescriptor descriptor{0xdeadbeefu, delaylab::plugin_abi_version,
                                                     DELAYLAB_BUILD_FINGERPRINT, sizeof(delaylab::PluginDescriptor),
                                                     delaylab::PluginKind::predictor, {"bad_magic", "0", ""},
                                                     nullptr, nullptr};
  return &descriptor;
}
