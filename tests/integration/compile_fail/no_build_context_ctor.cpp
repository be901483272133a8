// Must NOT compile: a predictor without a constructor taking
// (const delaylab::BuildContext&). Expected: the static_assert "needs a constructor taking".
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class NoCtor final : public Predictor {
 public:
  static constexpr PluginInfo info{"no_ctor", "1.0.0", "default constructor only"};
  static std::vector<ParamDecl> parameters() { return {}; }
  NoCtor() : Predictor(1) {}

 protected:
  void do_update(double, std::span<double>, std::span<double>) override {}
  void do_advance(double) override {}
};
}  // namespace

DELAYLAB_PLUGIN(NoCtor)
