// mkfp — the modified Kalman filter predictor (Eqs. 28-29): the model of
// Eqs. 6-7 augmented with an integrated-white-noise disturbance x_p
// (Eq. 27) that enters each process state through Γ1, so that steps and
// model error are estimated and removed (G_F(1) = 1, Eq. 30).
// Extra signal `disturbance`: the estimate x̂_p(t), in the units of the
// process-state input (for the first-order plant at rest, c·ξ).
#include "../kalman_predictor.hpp"

namespace {
using namespace delaylab;

class Mkfp final : public plugins::KalmanPredictor {
 public:
  static constexpr PluginInfo info{"mkfp", "1.0.0",
                                   "modified KFP with an integrated-white-noise disturbance model (Eqs. 28-29)"};
  static std::vector<ParamDecl> parameters() { return plugins::kalman_predictor_parameters(); }
  explicit Mkfp(const BuildContext& ctx)
      : KalmanPredictor(ctx, disturbance_augmented_state_space(*ctx.model, ctx.params.numbers("gamma1")),
                        {"disturbance"}, {"x̂_p(t)"}) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    extra[0] = filter_update(y, yhat)(0);  // x̂_p: x_p is the first state of Eq. 28
  }
  Linearity do_linearity() const override { return linearity_of({0}); }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return lanes_of({0}); }
};
}  // namespace

DELAYLAB_PLUGIN(Mkfp)
