// random_walk — integrated white noise, ξ(t) = ξ(t−1) + σ e(t), ξ(−1) = 0:
// the MKFP's own disturbance model (Eq. 27 with Gaussian increments), which
// random_steps is with increments at random times. σ² = variance.
#include <delaylab/plugin.hpp>
#include <delaylab/random_lanes.hpp>

#include <cmath>

namespace {
using namespace delaylab;

class RandomWalk final : public Disturbance {
 public:
  static constexpr PluginInfo info{"random_walk", "1.0.0",
                                   "integrated white noise ξ(t) = ξ(t−1) + σ e(t), the MKFP's disturbance model (Eq. 27)"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("variance", 1e-4).at_least(0.0).in_unit("per sample").written("σ²").describe(
        "variance σ² of each increment")};
  }
  explicit RandomWalk(const BuildContext& ctx) : rng_(ctx.rng), sd_(std::sqrt(ctx.params.number("variance"))) {}

 protected:
  void do_values(long, std::span<double> out) override {
    for (double& v : out) v = level_ += sd_ * rng_.normal();
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override { return std::make_unique<Lanes>(sd_); }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    level_ = 0.0;
    return true;
  }
  // x(t) = ξ(t−1): x(t+1) = x(t) + σ e(t), ξ(t) = x(t) + σ e(t)
  Linearity do_linearity() const override {
    LinearRealization r;
    r.noises = {"e"};
    r.A = Eigen::MatrixXd::Ones(1, 1);
    r.B = Eigen::MatrixXd::Constant(1, 1, sd_);
    r.C = Eigen::MatrixXd::Ones(1, 1);
    r.D = Eigen::MatrixXd::Constant(1, 1, sd_);
    return Linearity::of(std::move(r));
  }

 private:
  // do_values on every lane at once, the block's normals drawn in one loop (<delaylab/lanes.hpp>)
  class Lanes final : public DisturbanceLanes {
   public:
    explicit Lanes(double sd) : sd_(sd) {}
    void restart(std::span<const RandomStream, lane_width> streams) override {
      rng_ = RandomLanes<lane_width>(streams);
      level_ = LaneDouble(0.0);
    }
    void values(long, std::span<double> out) override {
      rng_.fill_normals(out.data(), out.size() / lane_width);  // the block's draws, then the walk over them
      for (std::size_t i = 0; i < out.size(); i += lane_width)
        (level_ += sd_ * LaneDouble::load(out.data() + i)).store(out.data() + i);
    }

   private:
    RandomLanes<lane_width> rng_;
    double sd_;
    LaneDouble level_;
  };

  RandomStream rng_;
  double sd_, level_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(RandomWalk)
