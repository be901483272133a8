// smith — the Smith predictor (Eq. 16) with the exponential filter of Fig. 4
// on the model error (docs/conventions.md, conventions 8 and 10):
//
//   y_e(t) = y(t) − G_m u(t)                       model error
//   y_f(t) = α y_e(t) + (1 − α) y_f(t−1)           α = 1: no filter (G_F = 1)
//   ŷ(t+i|t) = y_p(t+i−d) + y_f(t),  i = 0 … d     y_p = G_p u, so ŷ(t+d|t) = G_p u(t) + y_f(t)
//
// G_p u and G_m u come from the design model's state space (Eqs. 6-7) run
// open loop: x_n(t) = y_p(t) and x_{n+d−i}(t) = y_p(t+i−d), so
// ŷ(t+i|t) = x_{n+d−i}(t) + y_f(t) and G_m u(t) = x_{n+d}(t).
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class SmithPredictor final : public Predictor {
 public:
  static constexpr PluginInfo info{"smith", "1.0.0", "Smith predictor (Eq. 16) with an exponential filter (Fig. 4)"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("alpha", 1.0).range(0.0, 1.0).written("α").describe(
        "exponential filter constant on the model error; 1 = no filter")};
  }
  explicit SmithPredictor(const BuildContext& ctx)
      : Predictor(ctx.model->delay, {"y_f"}, {"y_f(t)"}),
        model_ss_(augmented_state_space(*ctx.model)),
        sim_(model_ss_),
        alpha_(ctx.params.number("alpha")) {
    if (alpha_ <= 0.0) throw ParamError("alpha", "alpha = 0 never updates the filter (no feedback); use 0 < alpha ≤ 1");
  }

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    const double* y_p = sim_.outputs();  // y_p[i] = x_{n+d−i}(t) = y_p(t+i−d)
    const double y_e = y - y_p[0];       // y(t) − G_m u(t)
    const double y_f = alpha_ == 1.0 ? y_e : alpha_ * y_e + (1.0 - alpha_) * y_f_;  // α = 1: no filter
    // ŷ(t+d|t) on its own, first: the controller reads it next, and a value
    // stored alone is forwarded to that read at once (one stored as half of
    // a vector may not be)
    const std::size_t d = yhat.size() - 1;
    yhat[d] = y_p[d] + y_f;
    for (std::size_t i = 0; i < d; ++i) yhat[i] = y_p[i] + y_f;
    y_f_ = extra[0] = y_f;
  }
  void do_advance(double u) override { sim_.step(u); }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return std::make_unique<Lanes>(*this); }
  // State [x_m (the design model's Eqs. 6-7, run open loop); y_f(t−1)];
  // inputs y, u. With y_e = y − Θx_m and y_f = α y_e + (1 − α) y_f(t−1):
  // ŷ(t+i|t) = x_m[k_i] + y_f (k_i = prediction_index(i)), extra y_f.
  Linearity do_linearity() const override {
    const StateSpace& ss = model_ss_;
    const int N = ss.size(), d = ss.d, S = N + 1, P = d + 2;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, 2);
    r.C = Eigen::MatrixXd::Zero(P, S);
    r.D = Eigen::MatrixXd::Zero(P, 2);
    Eigen::RowVectorXd yf_state(S);  // y_f as a function of the state (its y column is α)
    yf_state << -alpha_ * ss.theta, 1.0 - alpha_;
    r.A.topLeftCorner(N, N) = ss.phi;
    r.B.block(0, 1, N, 1) = ss.lambda;
    r.A.row(N) = yf_state;
    r.B(N, 0) = alpha_;
    for (int i = 0; i <= d; ++i) {
      r.C.row(i) = yf_state;
      r.C(i, ss.prediction_index(i)) += 1.0;
      r.D(i, 0) = alpha_;
    }
    r.C.row(d + 1) = yf_state;
    r.D(d + 1, 0) = alpha_;
    return Linearity::of(std::move(r));
  }
  bool do_restart(const RandomStream&) override {
    sim_.reset();
    y_f_ = 0.0;
    return true;
  }

 private:
  // do_update and do_advance on every lane at once (<delaylab/lanes.hpp>)
  class Lanes final : public PredictorLanes {
   public:
    explicit Lanes(const SmithPredictor& p) : sim_(p.sim_), alpha_(p.alpha_), d_(static_cast<std::size_t>(p.delay())) {}
    void restart(std::span<const RandomStream, lane_width>) override {
      sim_.reset();
      y_f_ = LaneDouble(0.0);
    }
    void update(const double* y_in, double* yhat, double* extra) override {
      const LaneDouble* y_p = sim_.outputs();
      const LaneDouble y_e = LaneDouble::load(y_in) - y_p[0];
      const LaneDouble y_f = alpha_ == 1.0 ? y_e : alpha_ * y_e + (1.0 - alpha_) * y_f_;
      for (std::size_t i = 0; i <= d_; ++i) (y_p[i] + y_f).store(yhat + i * lane_width);
      y_f_ = y_f;
      y_f.store(extra);
    }
    void advance(const double* u) override { sim_.step(LaneDouble::load(u)); }

   private:
    StateSimulationLanes sim_;
    double alpha_;
    std::size_t d_;
    LaneDouble y_f_;
  };

  StateSpace model_ss_;
  StateSimulation sim_;
  double alpha_, y_f_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(SmithPredictor)
