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
  // ξ = mean + σ e, e the unit-variance noise; the mean is a constant state
  // set at sample 0
  Linearity do_linearity() const override {
    LinearRealization r;
    r.noises = {"e"};
    r.A = Eigen::MatrixXd::Ones(1, 1);
    r.B = Eigen::MatrixXd::Zero(1, 1);
    r.C = Eigen::MatrixXd::Ones(1, 1);
    r.D = Eigen::MatrixXd::Constant(1, 1, sd_);
    r.jumps.push_back({0, Eigen::VectorXd::Constant(1, mean_)});
    return Linearity::of(std::move(r));
  }

 private:
  RandomStream rng_;
  double sd_, mean_;
};
}  // namespace

DELAYLAB_PLUGIN(WhiteDisturbance)
