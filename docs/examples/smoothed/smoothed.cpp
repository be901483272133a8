// smoothed — the worked example of docs/plugin-guide.md: a predictor with no
// process model, which smooths the measurement exponentially,
//   y_s(t) = λ y(t) + (1 − λ) y_s(t−1),   ŷ(t+i|t) = y_s(t) for i = 0 … d,
// and records y_s as an extra signal. It is linear, so it says so exactly.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class Smoothed final : public Predictor {
 public:
  static constexpr PluginInfo info{"smoothed", "1.0.0", "no model: ŷ(t+i|t) = the measurement, smoothed exponentially"};

  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("lambda", 0.5)
                .above(0.0)
                .at_most(1.0)
                .written("λ")
                .describe("weight of the newest measurement; 1: no smoothing")};
  }

  explicit Smoothed(const BuildContext& ctx)
      : Predictor(ctx.model->delay, {"y_s"}, {"y_s(t)"}), lambda_(ctx.params.number("lambda")) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    y_s_ = lambda_ * y + (1.0 - lambda_) * y_s_;
    std::fill(yhat.begin(), yhat.end(), y_s_);
    extra[0] = y_s_;
  }
  void do_advance(double) override {}  // no model: u(t) is not needed

  // Back to the state it was built in, for the next replicate.
  bool do_restart(const RandomStream&) override {
    y_s_ = 0.0;
    return true;
  }

  // One state, x(t) = y_s(t−1). Inputs [y(t), u(t)]; outputs ŷ(t|t) … ŷ(t+d|t), then y_s(t):
  //   x(t+1) = (1 − λ) x(t) + λ y(t),   every output = (1 − λ) x(t) + λ y(t).
  Linearity do_linearity() const override {
    const int outputs = delay() + 2;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Constant(1, 1, 1.0 - lambda_);
    r.B = Eigen::MatrixXd::Zero(1, 2);
    r.B(0, 0) = lambda_;
    r.C = Eigen::MatrixXd::Constant(outputs, 1, 1.0 - lambda_);
    r.D = Eigen::MatrixXd::Zero(outputs, 2);
    r.D.col(0).setConstant(lambda_);
    return Linearity::of(std::move(r));
  }

 private:
  double lambda_;
  double y_s_ = 0.0;  // at rest (convention 1)
};
}  // namespace

DELAYLAB_PLUGIN(Smoothed)
