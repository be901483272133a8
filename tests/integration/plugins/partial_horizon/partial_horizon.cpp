// A valid predictor that provides only ŷ(t+d|t) (first_horizon() = d): a
// controller that reads more of the horizon must refuse it.
#include <delaylab/plugin.hpp>

namespace {
class PartialHorizon final : public delaylab::Predictor {
 public:
  static constexpr delaylab::PluginInfo info{"partial_horizon", "1.0.0", "test: provides only ŷ(t+d|t) = y(t)"};
  static std::vector<delaylab::ParamDecl> parameters() { return {}; }
  explicit PartialHorizon(const delaylab::BuildContext& ctx) : Predictor(ctx.model->delay) {}
  int first_horizon() const override { return delay(); }

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override { yhat.back() = y; }
  void do_advance(double) override {}
};
}  // namespace

DELAYLAB_PLUGIN(PartialHorizon)
