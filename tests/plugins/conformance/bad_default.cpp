// test_bad_default — a predictor ŷ(t+i|t) = g · y(t) whose declared default
// g = 2 lies outside its own declared range [0, 1]: `delaylab check-plugin`
// must FAIL its "parameters" check, naming the parameter.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class BadDefault final : public Predictor {
 public:
  static constexpr PluginInfo info{"test_bad_default", "0.0.1", "test plugin: a default outside its declared range"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("gain", 2.0).range(0.0, 1.0).describe("the gain g")};
  }
  explicit BadDefault(const BuildContext& ctx) : Predictor(ctx.model->delay), gain_(ctx.params.number("gain")) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    std::fill(yhat.begin(), yhat.end(), gain_ * y);
  }
  void do_advance(double) override {}

 private:
  double gain_;
};
}  // namespace

DELAYLAB_PLUGIN(BadDefault)
