// random_steps — steps of random height at random times: integrated white
// noise, the paper's disturbance model (Eq. 27): ξ(t) = ξ(t−1) + p(t), where
// p(t) is zero except, with probability `rate` per sample, a normal draw of
// standard deviation `size`.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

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
        rate_(ctx.params.number("rate")),
        size_(ctx.params.number("size")),
        at_(static_cast<long>(ctx.params.integer("at"))) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (t0 + static_cast<long>(i) >= at_ && rng_.uniform() < rate_) level_ += size_ * rng_.normal();
      out[i] = level_;
    }
  }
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
  RandomStream rng_;
  double rate_, size_, level_ = 0.0;
  long at_;
};
}  // namespace

DELAYLAB_PLUGIN(RandomSteps)
