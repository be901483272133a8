// A descriptor with the right ABI version and fingerprint but another
// descriptor_size (a plugin whose <delaylab/plugin.hpp> had a longer
// PluginDescriptor). The loader must refuse it, and its message must say
// that the size differs: the two fingerprints it could print are identical.
#include <delaylab/plugin.hpp>

extern "C" BOOST_SYMBOL_EXPORT const delaylab::PluginDescriptor* delaylab_plugin_descriptor() {
  static const delaylab::PluginDescriptor descriptor{delaylab::descriptor_magic,
                                                     delaylab::plugin_abi_version,
                                                     DELAYLAB_BUILD_FINGERPRINT,
                                                     sizeof(delaylab::PluginDescriptor) + 24,
                                                     static_cast<delaylab::PluginKind>(0),
                                                     {nullptr, nullptr, nullptr},
                                                     nullptr,
                                                     nullptr};
  return &descriptor;
}
