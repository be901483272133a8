// drift — a ramp that starts at a random time, as a sticking valve or fouling
// does: ξ(t) = slope · (t − t0) for t0 ≤ t < t0 + duration, then held (duration
// 0: forever), 0 before t0. The onset t0 is drawn from the run's stream,
// uniform over the samples earliest … latest, so every replicate drifts from
// another sample.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class DriftDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"drift", "1.0.0", "a ramp from a random sample (valve, fouling), then held"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("slope", 0.001).in_unit("per sample").describe("rise of ξ per sample once it drifts"),
            ParamDecl::integer("earliest", 0).at_least(0).in_unit("samples").describe("first sample the drift may start"),
            ParamDecl::integer("latest", -1).at_least(-1).in_unit("samples").describe(
                "last sample the drift may start (-1: the horizon's last)"),
            ParamDecl::integer("duration", 0).at_least(0).in_unit("samples").describe(
                "samples the drift lasts before ξ is held (0: forever)")};
  }
  explicit DriftDisturbance(const BuildContext& ctx)
      : rng_(ctx.rng),
        slope_(ctx.params.number("slope")),
        earliest_(static_cast<long>(ctx.params.integer("earliest"))),
        latest_(ctx.params.integer("latest") < 0 ? std::max(0L, ctx.samples - 1) : static_cast<long>(ctx.params.integer("latest"))),
        duration_(static_cast<long>(ctx.params.integer("duration"))) {
    if (latest_ < earliest_)
      throw ParamError("latest", "the latest onset (sample " + std::to_string(latest_) + ") is before the earliest (" +
                                     std::to_string(earliest_) + ")");
    draw_onset();
  }

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) {
      const long t = t0 + static_cast<long>(i);
      const long k = duration_ > 0 ? std::min(t - onset_, duration_) : t - onset_;
      out[i] = t < onset_ ? 0.0 : slope_ * static_cast<double>(k);
    }
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    draw_onset();
    return true;
  }
  Linearity do_linearity() const override {
    return Linearity::none("the drift starts at a random sample (uniform over earliest … latest): the runs are not "
                           "one linear system's response, and a mean over the onsets is not a run's behaviour");
  }

 private:
  RandomStream rng_;
  double slope_;
  long earliest_, latest_, duration_, onset_ = 0;

  void draw_onset() {
    const double span = static_cast<double>(latest_ - earliest_ + 1);
    onset_ = earliest_ + std::min(latest_ - earliest_, static_cast<long>(rng_.uniform() * span));
  }
};
}  // namespace

DELAYLAB_PLUGIN(DriftDisturbance)
