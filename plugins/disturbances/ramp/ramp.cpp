// ramp — ξ(t) = slope · (t − at) for at ≤ t < at + duration, then held.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include "../time_only_lanes.hpp"

#include <algorithm>

namespace {
using namespace delaylab;

class RampDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"ramp", "1.0.0", "ramp disturbance: ξ rises by `slope` per sample from `at`"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", 0).written("ramp start").range(0, max_samples).in_unit("samples").describe("sample where the ramp starts"),
            ParamDecl::number("slope", 0.01).written("ramp slope").in_unit("per sample").describe("rise of ξ per sample"),
            ParamDecl::integer("duration", 0).written("ramp duration").range(0, max_samples).in_unit("samples").describe(
                "samples the ramp lasts before ξ is held (0: forever)")};
  }
  explicit RampDisturbance(const BuildContext& ctx)
      : ramp_{static_cast<long>(ctx.params.integer("at")), static_cast<long>(ctx.params.integer("duration")),
              ctx.params.number("slope")} {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = ramp_(t0 + static_cast<long>(i));
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override {
    return std::make_unique<disturbances::TimeOnlyLanes<Ramp>>(ramp_);
  }
  bool do_restart(const RandomStream&) override { return true; }  // no state
  // x = [level, slope], level⁺ = level + slope, ξ = level: the slope jumps
  // in at `at`, and out again after `duration` samples
  Linearity do_linearity() const override {
    LinearRealization r;
    r.A = (Eigen::MatrixXd(2, 2) << 1.0, 1.0, 0.0, 1.0).finished();
    r.B = Eigen::MatrixXd::Zero(2, 0);
    r.C = (Eigen::MatrixXd(1, 2) << 1.0, 0.0).finished();
    r.D = Eigen::MatrixXd::Zero(1, 0);
    r.jumps.push_back({ramp_.at, Eigen::Vector2d(0.0, ramp_.slope)});
    if (ramp_.duration > 0) r.jumps.push_back({ramp_.at + ramp_.duration, Eigen::Vector2d(0.0, -ramp_.slope)});
    return Linearity::of(std::move(r));
  }

 private:
  struct Ramp {
    long at, duration;
    double slope;
    double operator()(long t) const {
      const long k = duration > 0 ? std::min(t - at, duration) : t - at;
      return t < at ? 0.0 : slope * static_cast<double>(k);
    }
  };
  Ramp ramp_;
};
}  // namespace

DELAYLAB_PLUGIN(RampDisturbance)
