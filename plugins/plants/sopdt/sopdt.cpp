// sopdt — second order plus dead time, sampled exactly with a zero-order hold
// at ts seconds (../continuous_plant.hpp), in either of two forms:
//   K e^(−θs) / ((τ1 s + 1)(τ2 s + 1))          tau1, tau2
//   K ωn² e^(−θs) / (s² + 2ζωn s + ωn²)         zeta, omega_n (ζ < 1: underdamped)
#include "../continuous_plant.hpp"

namespace {
using namespace delaylab;

class SopdtPlant final : public plants::ContinuousPlant {
 public:
  static constexpr PluginInfo info{
      "sopdt", "1.0.0",
      "second order plus dead time, by τ1, τ2 or by ζ, ωn, sampled exactly at ts seconds"};
  static std::vector<ParamDecl> parameters() { return parameters_of("sopdt"); }
  explicit SopdtPlant(const BuildContext& ctx) : ContinuousPlant(ctx, "sopdt") {}
};
}  // namespace

DELAYLAB_PLUGIN(SopdtPlant)
