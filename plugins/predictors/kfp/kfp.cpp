// kfp — the Kalman filter predictor (Eqs. 6-12) on the augmented model of
// Eqs. 6-7: ŷ(t+i|t) = x̂_{n+d−i}(t), the minimum-variance predictions of the
// future outputs for white process noise on the n process states (through
// Γ1) and white measurement noise. Tuned by rw_over_rv (convention 9).
#include "../kalman_predictor.hpp"

namespace {
using namespace delaylab;

class Kfp final : public Predictor {
 public:
  static constexpr PluginInfo info{"kfp", "1.0.0", "Kalman filter predictor (Eqs. 6-12), time-varying or steady-state"};
  static std::vector<ParamDecl> parameters() { return plugins::kalman_predictor_parameters(); }
  explicit Kfp(const BuildContext& ctx)
      : Predictor(ctx.model->delay),
        kf_(augmented_state_space(*ctx.model, plugins::gamma1_of(ctx.params)), ctx.params) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override { kf_.update(y, yhat); }
  void do_advance(double u) override { kf_.advance(u); }
  bool do_restart(const RandomStream&) override {
    kf_.reset();
    return true;
  }

 private:
  plugins::KalmanPredictor kf_;
};
}  // namespace

DELAYLAB_PLUGIN(Kfp)
