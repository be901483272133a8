// fopdt — first order plus dead time, K e^(−θs) / (τs + 1), sampled exactly
// with a zero-order hold at ts seconds (../continuous_plant.hpp). θ need not
// be a whole number of samples. τ < 0 is an unstable process; K is still its
// static gain, whose sign is the opposite of its high-frequency gain's, so a
// stabilizing proportional gain has K·Kp < −1.
#include "../continuous_plant.hpp"

namespace {
using namespace delaylab;

class FopdtPlant final : public plants::ContinuousPlant {
 public:
  static constexpr PluginInfo info{"fopdt", "1.0.0",
                                   "first order plus dead time K e^(−θs)/(τs + 1), sampled exactly at ts seconds"};
  static std::vector<ParamDecl> parameters() { return parameters_of("fopdt"); }
  explicit FopdtPlant(const BuildContext& ctx) : ContinuousPlant(ctx, "fopdt") {}
};
}  // namespace

DELAYLAB_PLUGIN(FopdtPlant)
