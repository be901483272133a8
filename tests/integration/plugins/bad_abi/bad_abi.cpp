// A descriptor built for the next plugin ABI version. Only the handshake
// fields are meaningful: everything after them is null, so a loader that reads
// past the handshake before checking it (calls parameters(), reads the kind or
// the name) crashes or reports the wrong problem instead of the ABI mismatch.
#include <delaylab/plugin.hpp>

extern "C" BOOST_SYMBOL_EXPORT const delaylab::PluginDescriptor* delaylab_plugin_descriptor() {
  static const delaylab::PluginDescriptor descriptor{delaylab::descriptor_magic,
                                                     delaylab::plugin_abi_version + 1,
                                                     DELAYLAB_BUILD_FINGERPRINT,
                                                     sizeof(delaylab::PluginDescriptor),
                                                     static_cast<delaylab::PluginKind>(0),
                                                     {nullptr, nullptr, nullptr},
                                                     nullptr,
                                                     nullptr};
  return &descriptor;
}
