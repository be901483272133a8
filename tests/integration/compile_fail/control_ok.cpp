// The control for the compile-failure tests: the same build settings and a
// correct plugin class compile. Without it, a compile-failure test could pass
// for an unrelated reason (a missing include path, a broken flag).
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class Fine final : public Disturbance {
 public:
  static constexpr PluginInfo info{"fine", "1.0.0", "a correct plugin"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit Fine(const BuildContext&) {}

 protected:
  void do_values(long, std::span<double> out) override { std::fill(out.begin(), out.end(), 0.0); }
};
}  // namespace

DELAYLAB_PLUGIN(Fine)
