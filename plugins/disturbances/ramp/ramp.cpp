// ramp — ξ(t) = slope · (t − at) for at ≤ t < at + duration, then held.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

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
      : at_(static_cast<long>(ctx.params.integer("at"))),
        duration_(static_cast<long>(ctx.params.integer("duration"))),
        slope_(ctx.params.number("slope")) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) {
      const long t = t0 + static_cast<long>(i);
      const long k = duration_ > 0 ? std::min(t - at_, duration_) : t - at_;
      out[i] = t < at_ ? 0.0 : slope_ * static_cast<double>(k);
    }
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
    r.jumps.push_back({at_, Eigen::Vector2d(0.0, slope_)});
    if (duration_ > 0) r.jumps.push_back({at_ + duration_, Eigen::Vector2d(0.0, -slope_)});
    return Linearity::of(std::move(r));
  }

 private:
  long at_, duration_;
  double slope_;
};
}  // namespace

DELAYLAB_PLUGIN(RampDisturbance)
