// drift — a ramp that starts at a random time, as a sticking valve or fouling
// does: ξ(t) = slope · (t − t0) for t0 ≤ t < t0 + duration, then held (duration
// 0: forever), 0 before t0. The onset t0 is drawn from the run's stream,
// uniform over the samples earliest … latest, so every replicate drifts from
// another sample.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include <algorithm>
#include <array>

namespace {
using namespace delaylab;

class DriftDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"drift", "1.0.0", "a ramp from a random sample (valve, fouling), then held"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("slope", 0.001).written("drift slope").in_unit("per sample").describe("rise of ξ per sample once it drifts"),
            ParamDecl::integer("earliest", 0).written("earliest drift start").range(0, max_samples).in_unit("samples").describe("first sample the drift may start"),
            ParamDecl::integer("latest", -1).written("latest drift start").range(-1, max_samples).in_unit("samples").describe(
                "last sample the drift may start (-1: the horizon's last)"),
            ParamDecl::integer("duration", 0).written("drift duration").range(0, max_samples).in_unit("samples").describe(
                "samples the drift lasts before ξ is held (0: forever)")};
  }
  explicit DriftDisturbance(const BuildContext& ctx)
      : rng_(ctx.rng),
        drift_{ctx.params.number("slope"), static_cast<long>(ctx.params.integer("earliest")),
               ctx.params.integer("latest") < 0 ? std::max(0L, ctx.samples - 1) : static_cast<long>(ctx.params.integer("latest")),
               static_cast<long>(ctx.params.integer("duration"))} {
    if (drift_.latest < drift_.earliest)
      throw ParamError("latest", "the latest onset (sample " + std::to_string(drift_.latest) + ") is before the earliest (" +
                                     std::to_string(drift_.earliest) + ")");
    onset_ = drift_.onset(rng_);
  }

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = drift_.value(t0 + static_cast<long>(i), onset_);
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    onset_ = drift_.onset(rng_);
    return true;
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override { return std::make_unique<Lanes>(drift_); }
  Linearity do_linearity() const override {
    return Linearity::none("the drift starts at a random sample (uniform over earliest … latest): the runs are not "
                           "one linear system's response, and a mean over the onsets is not a run's behaviour");
  }

 private:
  struct Drift {
    double slope;
    long earliest, latest, duration;
    // the onset, uniform over earliest … latest
    long onset(RandomStream& rng) const {
      const double span = static_cast<double>(latest - earliest + 1);
      return earliest + std::min(latest - earliest, static_cast<long>(rng.uniform() * span));
    }
    double value(long t, long onset) const {
      const long k = duration > 0 ? std::min(t - onset, duration) : t - onset;
      return t < onset ? 0.0 : slope * static_cast<double>(k);
    }
  };

  // Each lane's onset from its stream, then its values (<delaylab/lanes.hpp>).
  class Lanes final : public DisturbanceLanes {
   public:
    explicit Lanes(const Drift& drift) : drift_(drift) {}
    void restart(std::span<const RandomStream, lane_width> streams) override {
      for (std::size_t k = 0; k < lane_width; ++k) {
        RandomStream rng = streams[k];
        onset_[k] = drift_.onset(rng);
      }
    }
    void values(long t0, std::span<double> out) override {
      for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = drift_.value(t0 + static_cast<long>(i / lane_width), onset_[i % lane_width]);
    }

   private:
    Drift drift_;
    std::array<long, lane_width> onset_{};
  };

  RandomStream rng_;
  Drift drift_;
  long onset_ = 0;
};
}  // namespace

DELAYLAB_PLUGIN(DriftDisturbance)
