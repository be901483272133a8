// none — no delay compensation: ŷ(t+i|t) = y(t) for every i = 0 … d, so the
// controller acts on the measured output (e(t) = y*(t) − y(t)).
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class NoPredictor final : public Predictor {
 public:
  static constexpr PluginInfo info{"none", "1.0.0", "no delay compensation: ŷ(t+i|t) = y(t)"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit NoPredictor(const BuildContext& ctx) : Predictor(ctx.model->delay) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    std::fill(yhat.begin(), yhat.end(), y);
  }
  void do_advance(double) override {}
  bool do_restart(const RandomStream&) override { return true; }  // no state
  Linearity do_linearity() const override {  // no state: ŷ(t+i|t) = y(t)
    const int P = delay() + 1;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(0, 0);
    r.B = Eigen::MatrixXd::Zero(0, 2);
    r.C = Eigen::MatrixXd::Zero(P, 0);
    r.D = Eigen::MatrixXd::Zero(P, 2);
    r.D.col(0).setOnes();
    return Linearity::of(std::move(r));
  }
};
}  // namespace

DELAYLAB_PLUGIN(NoPredictor)
