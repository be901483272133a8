// tf — any proper transfer function with dead time, K e^(−θs) N(s)/D(s), by
// the coefficients of N and D (highest power of s first), sampled exactly
// with a zero-order hold at ts seconds (../continuous_plant.hpp).
// num = [1], den = [10, 1] is the fopdt with τ = 10 s.
#include "../continuous_plant.hpp"

namespace {
using namespace delaylab;

class TfPlant final : public plants::ContinuousPlant {
 public:
  static constexpr PluginInfo info{"tf", "1.0.0",
                                   "transfer function K e^(−θs) N(s)/D(s) by its coefficients, sampled exactly"};
  static std::vector<ParamDecl> parameters() { return parameters_of("tf"); }
  explicit TfPlant(const BuildContext& ctx) : ContinuousPlant(ctx, "tf") {}
};
}  // namespace

DELAYLAB_PLUGIN(TfPlant)
