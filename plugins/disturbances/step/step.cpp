// step — ξ(t) = size for t ≥ at, else 0.
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class StepDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"step", "1.0.0", "step disturbance: ξ(t) = size for t ≥ at"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", 0).at_least(0).in_unit("samples").describe("sample of the step"),
            ParamDecl::number("size", 1.0).describe("height of the step")};
  }
  explicit StepDisturbance(const BuildContext& ctx)
      : at_(static_cast<long>(ctx.params.integer("at"))), size_(ctx.params.number("size")) {}

 protected:
  double do_value(long t) override { return t >= at_ ? size_ : 0.0; }

 private:
  long at_;
  double size_;
};
}  // namespace

DELAYLAB_PLUGIN(StepDisturbance)
