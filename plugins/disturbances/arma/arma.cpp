// arma — coloured noise with given polynomials, A(q⁻¹) ξ(t) = C(q⁻¹) σ e(t),
// e white of unit variance, σ² = noise_variance (../arma_process.hpp).
// Stationary from the first sample unless start = "rest"; with start = "rest"
// A may have roots on the unit circle (a = [-1.0] is a random walk).
#include <delaylab/plugin.hpp>

#include "../arma_process.hpp"

namespace {
using namespace delaylab;

class ArmaDisturbance final : public Disturbance {
 public:
  static constexpr PluginInfo info{"arma", "1.0.0", "coloured noise A(q⁻¹) ξ = C(q⁻¹) σ e, stationary"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number_list("a", std::nullopt, 1).describe("A(q⁻¹) = 1 + a1 q⁻¹ + … + an q⁻ⁿ: [a1, …, an]"),
            ParamDecl::number_list("c", std::vector<double>{}).describe("C(q⁻¹) = 1 + c1 q⁻¹ + … + cm q⁻ᵐ: [c1, …, cm]"),
            ParamDecl::number("noise_variance", 0.01).at_least(0.0).written("σ²").describe(
                "variance σ² of the white noise e the filter is driven by"),
            disturbances::start_decl()};
  }
  explicit ArmaDisturbance(const BuildContext& ctx) : rng_(ctx.rng), process_(make(ctx.params)) {
    process_.restart(rng_);
  }

 protected:
  void do_values(long, std::span<double> out) override { process_.values(out, rng_); }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    process_.restart(rng_);
    return true;
  }
  Linearity do_linearity() const override { return Linearity::of(process_.realization()); }

 private:
  RandomStream rng_;
  disturbances::ArmaProcess process_;

  static disturbances::ArmaProcess make(const Params& p) {
    for (const char* name : {"a", "c"})
      for (double v : p.numbers(name))
        if (!std::isfinite(v)) throw ParamError(name, "coefficients must be finite");
    return {p.numbers("a"), p.numbers("c"), std::sqrt(p.number("noise_variance")), p.string("start") == "stationary", "a"};
  }
};
}  // namespace

DELAYLAB_PLUGIN(ArmaDisturbance)
