// arx — the ARX/ARMAX process with delay of Eqs. 1-7 (docs/conventions.md, conventions 2, 3, 5, 6).
//
//   x(t+1) = Φ x(t) + Λ u(t) + Γ w(t)          w white, variance process_noise_variance,
//                                               added to each of the n process states via Γ1
//   A(q⁻¹) D(t) = c ξ(t)                        the disturbance, at the output, no delay
//   y_true(t) = Θ x(t) + D(t),   y(t) = y_true(t) + v(t)   v white, measurement_noise_variance
//
// Equivalently A y_true(t) = q⁻⁽¹⁺ᵈ⁾ B' u(t) + c ξ(t) + (noise): the paper's
// difference equations, e.g. y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) + 0.9329 ξ(t).
// All states start at rest (convention 1). The simulation is the one every
// plant of ours runs (../arx_process.hpp).
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include "../arx_process.hpp"

namespace {

using namespace delaylab;
using plants::ArxProcess;

class ArxPlant final : public Plant {
 public:
  static constexpr PluginInfo info{"arx", "1.0.0", "ARX process with delay and process/measurement noise (Eqs. 1-7)"};

  static std::vector<ParamDecl> parameters() {
    return {
        ParamDecl::number_list("a", std::nullopt, 1).written("a₁ … a_n").describe(
            "A(q⁻¹) = 1 + a1 q⁻¹ + … + an q⁻ⁿ: [a1, …, an] (Eq. 2), n ≤ " + std::to_string(max_order)),
        ParamDecl::number_list("b", std::nullopt, 1).written("b₁ … b_n").describe("B'(q⁻¹) = b1 + b2 q⁻¹ + …: [b1, …, bn] (Eq. 5)"),
        ParamDecl::integer("delay").written("delay d").range(0, max_delay).in_unit("samples").describe(
            "d, the delay excluding the hold's one sample (Eq. 3)"),
        ParamDecl::number("disturbance_gain", 1.0).written("disturbance gain c").describe("c: ξ enters the output as c/A(q⁻¹) ξ(t)"),
        ParamDecl::number("process_noise_variance", 0.0).written("process noise variance").at_least(0.0).describe(
            "variance of the white noise w added to each process state through Γ1"),
        ParamDecl::number("measurement_noise_variance", 0.0).written("measurement noise variance").at_least(0.0).describe(
            "variance of the white noise v at the output"),
        ParamDecl::number_list("gamma1", std::vector<double>{}).written("Γ₁").describe("Γ1 (length n); empty: ones"),
    };
  }

  explicit ArxPlant(const BuildContext& ctx)
      : rng_(ctx.rng),
        process_(model_of(ctx.params), ctx.params.numbers("gamma1"), ctx.params.number("process_noise_variance"),
                 ctx.params.number("measurement_noise_variance"), ArxProcess::Entry::output) {}

  std::optional<ArxModel> model() const override { return process_.model(); }

 protected:
  Linearity do_linearity() const override { return Linearity::of(process_.realization()); }
  Measurement do_measure(double xi) override { return process_.measure_output(xi, rng_); }
  void do_advance(double u) override { process_.advance(u, rng_); }
  std::unique_ptr<PlantLanes> do_lanes() const override {
    return std::make_unique<plants::ArxProcessLanes>(process_, true);
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    process_.restart();
    return true;
  }

 private:
  RandomStream rng_;
  ArxProcess process_;

  static ArxModel model_of(const Params& p) {
    ArxModel m;
    m.a = p.numbers("a");
    m.b = p.numbers("b");
    if (m.a.size() > static_cast<std::size_t>(max_order))  // before the (n + d)² state space is built
      throw ParamError("a", "A(q⁻¹) has " + std::to_string(m.a.size()) + " coefficients; delaylab simulates orders n ≤ " +
                                std::to_string(max_order));
    m.delay = static_cast<int>(p.integer("delay"));  // declared in [0, max_delay]: an int holds it
    m.disturbance_gain = p.number("disturbance_gain");
    return m;
  }
};

}  // namespace

DELAYLAB_PLUGIN(ArxPlant)
