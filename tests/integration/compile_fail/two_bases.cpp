// Must NOT compile: the class derives from two interfaces (Predictor and
// Controller). Expected: the static_assert "... must derive from exactly one of ...".
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class Both final : public Predictor, public Controller {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::predictor;
  static constexpr PluginInfo info{"both", "1.0.0", "a predictor and a controller at once"};
  static std::vector<ParamDecl> parameters() { return {}; }
  explicit Both(const BuildContext& ctx) : Predictor(ctx.model->delay) {}

 protected:
  void do_update(double, std::span<double>, std::span<double>) override {}
  void do_advance(double) override {}
  double do_compute(const ControlInput&) override { return 0.0; }
};
}  // namespace

DELAYLAB_PLUGIN(Both)
