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
  double do_value(long) override { return mean_ + sd_ * rng_.normal(); }

 private:
  RandomStream rng_;
  double sd_, mean_;
};
}  // namespace

DELAYLAB_PLUGIN(WhiteDisturbance)
