// The control for the compile-failure tests: the same build settings and a
// correct plugin class compile. Without it, a compile-failure test could pass
// for an unrelated reason (a missing include path, a broken flag).
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class Fine final : public Disturbance {
 public:
  static constexpr PluginInfo info{"fine", "1.0.0", "a correct plugin"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit Fine(const BuildContext&) {}

 protected:
  double do_value(long) override { return 0.0; }
};
}  // namespace

DELAYLAB_PLUGIN(Fine)
