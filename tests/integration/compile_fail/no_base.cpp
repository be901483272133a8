// Must NOT compile: the class registered with DELAYLAB_PLUGIN derives from none
// of the four interfaces. The expected diagnostic is the static_assert in
// <delaylab/plugin.hpp>: "... must derive from exactly one of ...".
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class NotAPlugin {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::predictor;
  static constexpr PluginInfo info{"not_a_plugin", "1.0.0", "derives from nothing"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit NotAPlugin(const BuildContext&) {}
};
}  // namespace

DELAYLAB_PLUGIN(NotAPlugin)
