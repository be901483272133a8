// A well-formed predictor that declares the name "smith", which the built-in
// Smith predictor already uses: the loader must refuse the pair, naming both files.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class DuplicateSmith final : public Predictor {
 public:
  static constexpr PluginInfo info{"smith", "9.9.9", "test plugin: a second predictor named smith"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit DuplicateSmith(const BuildContext& ctx) : Predictor(ctx.model->delay) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    std::fill(yhat.begin(), yhat.end(), y);
  }
  void do_advance(double) override {}
};
}  // namespace

DELAYLAB_PLUGIN(DuplicateSmith)
