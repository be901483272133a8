// kfp — the Kalman filter predictor (Eqs. 6-12) on the augmented model of
// Eqs. 6-7: ŷ(t+i|t) = x̂_{n+d−i}(t), the minimum-variance predictions of the
// future outputs for white process noise on the n process states (through
// Γ1) and white measurement noise. Tuned by rw_over_rv (convention 9).
#include "../kalman_predictor.hpp"

namespace {
using namespace delaylab;

class Kfp final : public plugins::KalmanPredictor {
 public:
  static constexpr PluginInfo info{"kfp", "1.0.0", "Kalman filter predictor (Eqs. 6-12), time-varying or steady-state"};
  static std::vector<ParamDecl> parameters() { return plugins::kalman_predictor_parameters(); }
  explicit Kfp(const BuildContext& ctx)
      : KalmanPredictor(ctx, augmented_state_space(*ctx.model, ctx.params.numbers("gamma1"))) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override { filter_update(y, yhat); }
  Linearity do_linearity() const override { return linearity_of({}); }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return lanes_of({}); }
};
}  // namespace

DELAYLAB_PLUGIN(Kfp)
