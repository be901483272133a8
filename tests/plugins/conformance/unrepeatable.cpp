// test_unrepeatable — a disturbance ξ(t) = 0.001 · n with n counting the
// samples produced by every instance of the library together (a static
// counter): two instances of one seed differ, and its restart, which it
// claims, does not reset the counter. `delaylab check-plugin` must FAIL its
// "determinism" and "restart" checks.
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

long produced = 0;  // shared by every instance: the fault under test

class Unrepeatable final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_unrepeatable", "0.0.1", "test plugin: a disturbance that never repeats itself"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit Unrepeatable(const BuildContext&) {}

 protected:
  void do_values(long, std::span<double> out) override {
    for (double& v : out) v = 0.001 * static_cast<double>(produced++);
  }
  bool do_restart(const RandomStream&) override { return true; }
};
}  // namespace

DELAYLAB_PLUGIN(Unrepeatable)
