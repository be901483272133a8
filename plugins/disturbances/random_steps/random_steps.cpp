// random_steps — steps of random height at random times: integrated white
// noise, the paper's disturbance model (Eq. 27): ξ(t) = ξ(t−1) + p(t), where
// p(t) is zero except, with probability `rate` per sample, a normal draw of
// standard deviation `size`.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include <array>
#include <vector>

namespace {
using namespace delaylab;

class RandomSteps final : public Disturbance {
 public:
  static constexpr PluginInfo info{"random_steps", "1.0.0",
                                   "steps of random height at random times (integrated white noise, Eq. 27)"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("rate", 0.02).written("step rate").range(0.0, 1.0).in_unit("per sample").describe(
                "probability of a step at each sample"),
            ParamDecl::number("size", 0.1).written("step size σ").at_least(0.0).describe("standard deviation of a step's height"),
            ParamDecl::integer("at", 0).written("first step").range(0, max_samples).in_unit("samples").describe("first sample a step may occur")};
  }
  explicit RandomSteps(const BuildContext& ctx)
      : rng_(ctx.rng),
        steps_{ctx.params.number("rate"), ctx.params.number("size"), static_cast<long>(ctx.params.integer("at"))} {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = level_ = steps_.next(rng_, level_, t0 + static_cast<long>(i));
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override { return std::make_unique<Lanes>(steps_); }
  Linearity do_linearity() const override {
    return Linearity::none(
        "steps come at random times (each sample with probability `rate`): the increments are not Gaussian "
        "white noise, so the second moments of a random walk would not describe the runs' distribution");
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    level_ = 0.0;
    return true;
  }

 private:
  struct Steps {
    double rate, size;
    long at;
    // ξ(t) from ξ(t − 1): a step at t with probability `rate`, drawn from `rng`.
    double next(RandomStream& rng, double level, long t) const {
      if (t >= at && rng.uniform() < rate) level += size * rng.normal();
      return level;
    }
  };

  // Each lane by itself (<delaylab/lanes.hpp>): a lane draws a step's height
  // only when it has a step, so the lanes' draws do not keep in step.
  class Lanes final : public DisturbanceLanes {
   public:
    explicit Lanes(const Steps& steps) : steps_(steps) {}
    void restart(std::span<const RandomStream, lane_width> streams) override {
      rng_.assign(streams.begin(), streams.end());
      level_.fill(0.0);
    }
    void values(long t0, std::span<double> out) override {
      for (std::size_t k = 0; k < lane_width; ++k)
        for (std::size_t i = k; i < out.size(); i += lane_width)
          out[i] = level_[k] = steps_.next(rng_[k], level_[k], t0 + static_cast<long>(i / lane_width));
    }

   private:
    Steps steps_;
    std::vector<RandomStream> rng_;
    std::array<double, lane_width> level_{};
  };

  RandomStream rng_;
  Steps steps_;
  double level_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(RandomSteps)
