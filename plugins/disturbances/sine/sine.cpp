// sine — ξ(t) = amplitude · sin(2π (t − at)/period + phase) for t ≥ at, else 0.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include "../time_only_lanes.hpp"

#include <cmath>
#include <numbers>

namespace {
using namespace delaylab;

class SineDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"sine", "1.0.0", "sinusoidal disturbance"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("amplitude", 1.0).written("amplitude").describe("peak value of ξ"),
            ParamDecl::number("period", 50.0).written("period").above(0.0).in_unit("samples").describe("period of the sine"),
            ParamDecl::number("phase", 0.0).written("phase").in_unit("rad").describe("phase at t = at"),
            ParamDecl::integer("at", 0).written("start").range(0, max_samples).in_unit("samples").describe("first sample with ξ ≠ 0")};
  }
  explicit SineDisturbance(const BuildContext& ctx)
      : sine_{ctx.params.number("amplitude"), 2.0 * std::numbers::pi / ctx.params.number("period"),
              ctx.params.number("phase"), static_cast<long>(ctx.params.integer("at"))} {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = sine_(t0 + static_cast<long>(i));
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override {
    return std::make_unique<disturbances::TimeOnlyLanes<Sine>>(sine_);
  }
  bool do_restart(const RandomStream&) override { return true; }  // no state
  // x = amplitude · [sin θ, cos θ], θ = ω (t − at) + phase, turned by ω each
  // sample; ξ = x[0]; x jumps to its value at θ = phase at sample `at`
  Linearity do_linearity() const override {
    const double c = std::cos(sine_.omega), s = std::sin(sine_.omega);
    LinearRealization r;
    r.A = (Eigen::MatrixXd(2, 2) << c, s, -s, c).finished();
    r.B = Eigen::MatrixXd::Zero(2, 0);
    r.C = (Eigen::MatrixXd(1, 2) << 1.0, 0.0).finished();
    r.D = Eigen::MatrixXd::Zero(1, 0);
    r.jumps.push_back({sine_.at, sine_.amplitude * Eigen::Vector2d(std::sin(sine_.phase), std::cos(sine_.phase))});
    return Linearity::of(std::move(r));
  }

 private:
  struct Sine {
    double amplitude, omega, phase;
    long at;
    double operator()(long t) const {
      return t < at ? 0.0 : amplitude * std::sin(omega * static_cast<double>(t - at) + phase);
    }
  };
  Sine sine_;
};
}  // namespace

DELAYLAB_PLUGIN(SineDisturbance)
