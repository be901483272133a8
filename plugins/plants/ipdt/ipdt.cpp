// ipdt — integrating process plus dead time, K e^(−θs)/s, or with a lag
// K e^(−θs)/(s(τs + 1)) (a level, a position), sampled exactly with a
// zero-order hold at ts seconds (../continuous_plant.hpp). K is the rate of
// change of y per unit of u, per second. A load (disturbance_entry =
// "input", the default) is an inflow or outflow the controller must balance.
#include "../continuous_plant.hpp"

namespace {
using namespace delaylab;

class IpdtPlant final : public plants::ContinuousPlant {
 public:
  static constexpr PluginInfo info{"ipdt", "1.0.0",
                                   "integrating plus dead time K e^(−θs)/s or K e^(−θs)/(s(τs + 1)), sampled exactly"};
  static std::vector<ParamDecl> parameters() { return parameters_of("ipdt"); }
  explicit IpdtPlant(const BuildContext& ctx) : ContinuousPlant(ctx, "ipdt") {}
};
}  // namespace

DELAYLAB_PLUGIN(IpdtPlant)
