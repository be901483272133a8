// my_gain_predictor — an out-of-tree test predictor: ŷ(t+i|t) = gain · y(t)
// for every i = 0 … d. With gain = 1 it is the built-in `none`; the round
// trip test checks the trace against that identity.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class MyGainPredictor final : public Predictor {
 public:
  static constexpr PluginInfo info{"my_gain", "0.3.0", "out-of-tree test predictor: ŷ(t+i|t) = gain · y(t)"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("gain", 1.0).range(0.0, 10.0).describe("factor on the measured output")};
  }
  explicit MyGainPredictor(const BuildContext& ctx) : Predictor(ctx.model->delay), gain_(ctx.params.number("gain")) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    std::fill(yhat.begin(), yhat.end(), gain_ * y);
  }
  void do_advance(double) override {}

 private:
  double gain_;
};
}  // namespace

DELAYLAB_PLUGIN(MyGainPredictor)
