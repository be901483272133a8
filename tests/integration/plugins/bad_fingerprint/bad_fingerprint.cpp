// A descriptor with the right ABI version but another toolchain's build
// fingerprint (a plugin compiled by another compiler or standard library).
// As for bad_abi, nothing after the handshake is valid.
#include <delaylab/plugin.hpp>

extern "C" BOOST_SYMBOL_EXPORT const delaylab::PluginDescriptor* delaylab_plugin_descriptor() {
  static const delaylab::PluginDescriptor descriptor{delaylab::descriptor_magic,
                                                     delaylab::plugin_abi_version,
                                                     "othercc-1.0;otherlib-1;cplusplus-201703L;eigen-3.3.0;ptr4",
                                                     sizeof(delaylab::PluginDescriptor),
                                                     static_cast<delaylab::PluginKind>(0),
                                                     {nullptr, nullptr, nullptr},
                                                     nullptr,
                                                     nullptr};
  return &descriptor;
}
