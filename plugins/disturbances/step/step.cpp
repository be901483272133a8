// step — ξ(t) = size for t ≥ at, else 0.
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

namespace {
using namespace delaylab;

class StepDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"step", "1.0.0", "step disturbance: ξ(t) = size for t ≥ at"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", 0).range(0, max_samples).in_unit("samples").describe("sample of the step"),
            ParamDecl::number("size", 1.0).describe("height of the step")};
  }
  explicit StepDisturbance(const BuildContext& ctx)
      : at_(static_cast<long>(ctx.params.integer("at"))), size_(ctx.params.number("size")) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = t0 + static_cast<long>(i) >= at_ ? size_ : 0.0;
  }
  bool do_restart(const RandomStream&) override { return true; }  // no state

 private:
  long at_;
  double size_;
};
}  // namespace

DELAYLAB_PLUGIN(StepDisturbance)
