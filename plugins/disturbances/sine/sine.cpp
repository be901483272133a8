// sine — ξ(t) = amplitude · sin(2π (t − at)/period + phase) for t ≥ at, else 0.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include <cmath>
#include <numbers>

namespace {
using namespace delaylab;

class SineDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"sine", "1.0.0", "sinusoidal disturbance"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("amplitude", 1.0).describe("peak value of ξ"),
            ParamDecl::number("period", 50.0).above(0.0).in_unit("samples").describe("period of the sine"),
            ParamDecl::number("phase", 0.0).in_unit("rad").describe("phase at t = at"),
            ParamDecl::integer("at", 0).range(0, max_samples).in_unit("samples").describe("first sample with ξ ≠ 0")};
  }
  explicit SineDisturbance(const BuildContext& ctx)
      : amplitude_(ctx.params.number("amplitude")),
        omega_(2.0 * std::numbers::pi / ctx.params.number("period")),
        phase_(ctx.params.number("phase")),
        at_(static_cast<long>(ctx.params.integer("at"))) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) {
      const long t = t0 + static_cast<long>(i);
      out[i] = t < at_ ? 0.0 : amplitude_ * std::sin(omega_ * static_cast<double>(t - at_) + phase_);
    }
  }
  bool do_restart(const RandomStream&) override { return true; }  // no state

 private:
  double amplitude_, omega_, phase_;
  long at_;
};
}  // namespace

DELAYLAB_PLUGIN(SineDisturbance)
