// none — no delay compensation: ŷ(t+i|t) = y(t) for every i = 0 … d, so the
// controller acts on the measured output (e(t) = y*(t) − y(t)).
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class NoPredictor final : public Predictor {
  // ŷ(t+i|t) = y(t) in every lane (<delaylab/lanes.hpp>)
  class Lanes final : public PredictorLanes {
   public:
    explicit Lanes(int d) : d_(static_cast<std::size_t>(d)) {}
    void restart(std::span<const RandomStream, lane_width>) override {}
    void update(const double* y, double* yhat, double*) override {
      for (std::size_t i = 0; i <= d_; ++i) std::copy(y, y + lane_width, yhat + i * lane_width);
    }
    void advance(const double*) override {}

   private:
    std::size_t d_;
  };

 public:
  static constexpr PluginInfo info{"none", "1.0.0", "no delay compensation: ŷ(t+i|t) = y(t)"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit NoPredictor(const BuildContext& ctx) : Predictor(ctx.model->delay) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    std::fill(yhat.begin(), yhat.end(), y);
  }
  void do_advance(double) override {}
  std::unique_ptr<PredictorLanes> do_lanes() const override { return std::make_unique<Lanes>(delay()); }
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
