// ar1 — first-order coloured noise: ξ(t) = φ ξ(t−1) + σ e(t), e white, with
// σ² = variance·(1 − φ²), so that `variance` is the variance of ξ itself.
// Stationary from the first sample unless start = "rest" (../arma_process.hpp).
// The correlation time is −1/ln φ samples.
#include <delaylab/plugin.hpp>

#include "../arma_process.hpp"

namespace {
using namespace delaylab;

class Ar1Disturbance final : public disturbances::ArmaDisturbanceBase {
 public:
  static constexpr PluginInfo info{"ar1", "1.0.0", "first-order coloured noise ξ(t) = φ ξ(t−1) + σ e(t), stationary"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("phi", 0.9).range(-1.0, 1.0).written("φ").describe(
                "the pole φ, |φ| < 1: ξ(t) = φ ξ(t−1) + σ e(t)"),
            ParamDecl::number("variance", 0.01).at_least(0.0).written("var ξ").describe("the variance of ξ (stationary)"),
            disturbances::start_decl()};
  }
  explicit Ar1Disturbance(const BuildContext& ctx) : ArmaDisturbanceBase(ctx, make(ctx.params)) {}

 private:
  static disturbances::ArmaProcess make(const Params& p) {
    const double phi = p.number("phi");
    if (!(std::fabs(phi) < 1.0)) throw ParamError("phi", "|φ| must be < 1 for a stationary process (it is " + format_value(phi) + ")");
    return {{-phi}, {}, std::sqrt(p.number("variance") * (1.0 - phi * phi)), p.string("start") == "stationary", "phi"};
  }
};
}  // namespace

DELAYLAB_PLUGIN(Ar1Disturbance)
