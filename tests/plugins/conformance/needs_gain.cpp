// test_needs_gain — a proportional controller, u(t) = g · (y*(t) − ŷ(t+d|t)),
// whose gain is required and declares no example: `delaylab check-plugin`
// cannot build it as it stands and asks for the value (exit 2, naming it),
// where a plugin whose required parameters have examples is built with them.
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class NeedsGain final : public Controller {
 public:
  static constexpr PluginInfo info{"test_needs_gain", "0.0.1", "test plugin: a P controller whose gain is required"};
  static std::vector<ParamDecl> parameters() { return {ParamDecl::number("gain").describe("proportional gain")}; }
  explicit NeedsGain(const BuildContext& ctx) : gain_(ctx.params.number("gain")) {}

 protected:
  double do_compute(const ControlInput& in) override {
    return gain_ * (in.setpoint[0] - in.prediction->delay_compensated());
  }

 private:
  double gain_;
};
}  // namespace

DELAYLAB_PLUGIN(NeedsGain)
