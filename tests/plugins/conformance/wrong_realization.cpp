// test_wrong_realization — a predictor ŷ(t+i|t) = g · y(t) whose linear
// realization claims the gain g · (1 + 1e-7): a lie too small for any
// statistics of `method = "both"` to see, which `delaylab check-plugin` must
// report as a FAIL of its "realization" check (and nothing else).
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class WrongRealization final : public Predictor {
 public:
  static constexpr PluginInfo info{"test_wrong_realization", "0.0.1",
                                   "test plugin: yhat = g y(t), with a realization whose gain is off by 1e-7"};
  static std::vector<ParamDecl> parameters() { return {ParamDecl::number("gain", 0.5).describe("the gain g")}; }
  explicit WrongRealization(const BuildContext& ctx) : Predictor(ctx.model->delay), gain_(ctx.params.number("gain")) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    for (double& v : yhat) v = gain_ * y;
  }
  void do_advance(double) override {}
  bool do_restart(const RandomStream&) override { return true; }
  Linearity do_linearity() const override {
    const int d = delay();
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(0, 0);
    r.B = Eigen::MatrixXd::Zero(0, 2);
    r.C = Eigen::MatrixXd::Zero(d + 1, 0);
    r.D = Eigen::MatrixXd::Zero(d + 1, 2);
    r.D.col(0).setConstant(gain_ * (1.0 + 1e-7));  // the lie
    return Linearity::of(std::move(r));
  }

 private:
  double gain_;
};
}  // namespace

DELAYLAB_PLUGIN(WrongRealization)
