// arma — coloured noise with given polynomials, A(q⁻¹) ξ(t) = C(q⁻¹) σ e(t),
// e white of unit variance, σ² = noise_variance (../arma_process.hpp).
// Stationary from the first sample unless start = "rest"; with start = "rest"
// A may have roots on the unit circle (a = [-1.0] is a random walk).
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include "../arma_process.hpp"

namespace {
using namespace delaylab;

class ArmaDisturbance final : public disturbances::ArmaDisturbanceBase {
 public:
  static constexpr PluginInfo info{"arma", "1.0.0", "coloured noise A(q⁻¹) ξ = C(q⁻¹) σ e, stationary"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number_list("a", std::nullopt, 1).written("a₁ … a_n").for_example(std::vector<double>{-0.8}).describe("A(q⁻¹) = 1 + a1 q⁻¹ + … + an q⁻ⁿ: [a1, …, an]"),
            ParamDecl::number_list("c", std::vector<double>{}).written("c₁ … c_m").describe("C(q⁻¹) = 1 + c1 q⁻¹ + … + cm q⁻ᵐ: [c1, …, cm]"),
            ParamDecl::number("noise_variance", 0.01).at_least(0.0).written("σ²").describe(
                "variance σ² of the white noise e the filter is driven by"),
            disturbances::start_decl()};
  }
  explicit ArmaDisturbance(const BuildContext& ctx) : ArmaDisturbanceBase(ctx, make(ctx.params)) {}

 private:
  static disturbances::ArmaProcess make(const Params& p) {
    for (const char* name : {"a", "c"}) {
      // before the stationary covariance of max(n, m) states is solved for
      if (p.numbers(name).size() > static_cast<std::size_t>(max_order))
        throw ParamError(name, std::to_string(p.numbers(name).size()) + " coefficients; delaylab simulates orders ≤ " +
                                   std::to_string(max_order));
      for (double v : p.numbers(name))
        if (!std::isfinite(v)) throw ParamError(name, "coefficients must be finite");
    }
    return {p.numbers("a"), p.numbers("c"), std::sqrt(p.number("noise_variance")), p.string("start") == "stationary", "a"};
  }
};
}  // namespace

DELAYLAB_PLUGIN(ArmaDisturbance)
