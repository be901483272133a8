// white — ξ(t) = mean + white normal noise of the given variance.
#include <delaylab/plugin.hpp>
#include <delaylab/random_lanes.hpp>

#include <cmath>

namespace {
using namespace delaylab;

class WhiteDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"white", "1.0.0", "white normal noise disturbance"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("variance", 1.0).written("variance of ξ").at_least(0.0).describe("variance of ξ"),
            ParamDecl::number("mean", 0.0).written("mean of ξ").describe("mean of ξ")};
  }
  explicit WhiteDisturbance(const BuildContext& ctx)
      : rng_(ctx.rng), sd_(std::sqrt(ctx.params.number("variance"))), mean_(ctx.params.number("mean")) {}

 protected:
  void do_values(long, std::span<double> out) override {
    for (double& v : out) v = mean_ + sd_ * rng_.normal();
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override { return std::make_unique<Lanes>(sd_, mean_); }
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
  // do_values on every lane at once, the block's normals drawn in one loop (<delaylab/lanes.hpp>)
  class Lanes final : public DisturbanceLanes {
   public:
    Lanes(double sd, double mean) : sd_(sd), mean_(mean) {}
    void restart(std::span<const RandomStream, lane_width> streams) override { rng_ = RandomLanes<lane_width>(streams); }
    void values(long, std::span<double> out) override {
      rng_.fill_normals(out.data(), out.size() / lane_width);  // the block's draws, then each as do_values makes it
      for (double& v : out) v = mean_ + sd_ * v;
    }

   private:
    RandomLanes<lane_width> rng_;
    double sd_, mean_;
  };

  RandomStream rng_;
  double sd_, mean_;
};
}  // namespace

DELAYLAB_PLUGIN(WhiteDisturbance)
