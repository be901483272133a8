// test_crash_on_nan — a proportional controller, u(t) = g · (y*(t) − ŷ(t+d|t)),
// that crashes (SIGSEGV) when y(t) is NaN: `delaylab check-plugin` must
// report the crash as a FAIL of its "bad-inputs" check, naming the input,
// and go on to its verdicts instead of crashing itself.
#include <delaylab/plugin.hpp>

#include <cmath>
#include <csignal>

namespace {
using namespace delaylab;

class CrashOnNan final : public Controller {
 public:
  static constexpr PluginInfo info{"test_crash_on_nan", "0.0.1", "test plugin: a P controller that crashes on a NaN y(t)"};
  static std::vector<ParamDecl> parameters() { return {ParamDecl::number("gain", -0.5).describe("proportional gain")}; }
  explicit CrashOnNan(const BuildContext& ctx) : gain_(ctx.params.number("gain")) {}

 protected:
  double do_compute(const ControlInput& in) override {
    if (std::isnan(in.y)) std::raise(SIGSEGV);
    return gain_ * (in.setpoint[0] - in.prediction->delay_compensated());
  }

 private:
  double gain_;
};
}  // namespace

DELAYLAB_PLUGIN(CrashOnNan)
