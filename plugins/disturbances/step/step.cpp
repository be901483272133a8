// step — ξ(t) = size for t ≥ at, else 0.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include "../time_only_lanes.hpp"

namespace {
using namespace delaylab;

class StepDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"step", "1.0.0", "step disturbance: ξ(t) = size for t ≥ at"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", 0).written("step time").range(0, max_samples).in_unit("samples").describe("sample of the step"),
            ParamDecl::number("size", 1.0).written("step size").describe("height of the step")};
  }
  explicit StepDisturbance(const BuildContext& ctx)
      : step_{static_cast<long>(ctx.params.integer("at")), ctx.params.number("size")} {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = step_(t0 + static_cast<long>(i));
  }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override {
    return std::make_unique<disturbances::TimeOnlyLanes<Step>>(step_);
  }
  bool do_restart(const RandomStream&) override { return true; }  // no state
  // ξ = x, x(t+1) = x(t), with a jump of `size` at sample `at`
  Linearity do_linearity() const override {
    LinearRealization r;
    r.A = Eigen::MatrixXd::Ones(1, 1);
    r.B = Eigen::MatrixXd::Zero(1, 0);
    r.C = Eigen::MatrixXd::Ones(1, 1);
    r.D = Eigen::MatrixXd::Zero(1, 0);
    r.jumps.push_back({step_.at, Eigen::VectorXd::Constant(1, step_.size)});
    return Linearity::of(std::move(r));
  }

 private:
  struct Step {
    long at;
    double size;
    double operator()(long t) const { return t >= at ? size : 0.0; }
  };
  Step step_;
};
}  // namespace

DELAYLAB_PLUGIN(StepDisturbance)
