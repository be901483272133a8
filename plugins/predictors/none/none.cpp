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
};
}  // namespace

DELAYLAB_PLUGIN(NoPredictor)
