// white — ξ(t) = mean + white normal noise of the given variance.
#include <delaylab/plugin.hpp>

#include <cmath>

namespace {
using namespace delaylab;

class WhiteDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"white", "1.0.0", "white normal noise disturbance"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("variance", 1.0).at_least(0.0).describe("variance of ξ"),
            ParamDecl::number("mean", 0.0).describe("mean of ξ")};
  }
  explicit WhiteDisturbance(const BuildContext& ctx)
      : rng_(ctx.rng), sd_(std::sqrt(ctx.params.number("variance"))), mean_(ctx.params.number("mean")) {}

 protected:
  void do_values(long, std::span<double> out) override {
    for (double& v : out) v = mean_ + sd_ * rng_.normal();
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    return true;
  }

 private:
  RandomStream rng_;
  double sd_, mean_;
};
}  // namespace

DELAYLAB_PLUGIN(WhiteDisturbance)
