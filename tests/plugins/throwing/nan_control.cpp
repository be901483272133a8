// test_nan_control — a proportional controller, u(t) = gain · (y*(t) − ŷ(t+d|t)),
// whose output is NaN at sample `at` (never when at < 0). For the tests of
// the engine: a non-finite u must end the run at its own sample, naming the
// signal (u) and this plugin, before the plant or predictor is handed it.
#include <delaylab/plugin.hpp>

#include <limits>

namespace {
using namespace delaylab;

class NanControl final : public Controller {
 public:
  static constexpr PluginInfo info{"test_nan_control", "0.0.1", "test plugin: a P controller whose u(t) is NaN at `at`"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("gain", -0.5).describe("proportional gain"),
            ParamDecl::integer("at", -1).at_least(-1).in_unit("samples").describe("sample of the NaN; -1: never")};
  }
  explicit NanControl(const BuildContext& ctx)
      : gain_(ctx.params.number("gain")), at_(static_cast<long>(ctx.params.integer("at"))) {}

 protected:
  double do_compute(const ControlInput& in) override {
    if (in.t == at_) return std::numeric_limits<double>::quiet_NaN();
    return gain_ * (in.setpoint[0] - in.prediction->delay_compensated());
  }

 private:
  double gain_;
  long at_;
};
}  // namespace

DELAYLAB_PLUGIN(NanControl)
