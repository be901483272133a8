#include <delaylab/plugin.hpp>

#include <limits>

namespace delaylab {

std::string_view to_string(PluginKind kind) noexcept {
  switch (kind) {
    case PluginKind::plant: return "plant";
    case PluginKind::disturbance: return "disturbance";
    case PluginKind::predictor: return "predictor";
    case PluginKind::controller: return "controller";
  }
  return "unknown";
}

Predictor::Predictor(int delay, std::vector<std::string> extra_signals, std::vector<std::string> extra_labels)
    : yhat_(static_cast<std::size_t>(delay < 0 ? 0 : delay) + 1, std::numeric_limits<double>::quiet_NaN()),
      extra_(extra_signals.size(), 0.0),
      extra_names_(std::move(extra_signals)),
      extra_labels_(std::move(extra_labels)),
      prediction_{yhat_, extra_},
      yhat_out_(yhat_),
      extra_out_(extra_) {
  if (delay < 0) throw ParamError("delay", "the delay d must be ≥ 0 samples");
  if (extra_labels_.empty()) extra_labels_ = extra_names_;
  if (extra_labels_.size() != extra_names_.size())
    throw Error("Predictor: " + std::to_string(extra_labels_.size()) + " labels for " +
                std::to_string(extra_names_.size()) + " extra signals");
}

}  // namespace delaylab

namespace delaylab {
PluginBase::~PluginBase() = default;
bool PluginBase::do_restart(const RandomStream&) { return false; }
Linearity PluginBase::do_linearity() const {
  return Linearity::none("the plugin provides no linear realization (Monte Carlo only)");
}
Error::~Error() = default;
PlantLanes::~PlantLanes() = default;
PredictorLanes::~PredictorLanes() = default;
ControllerLanes::~ControllerLanes() = default;
DisturbanceLanes::~DisturbanceLanes() = default;
std::unique_ptr<PlantLanes> Plant::do_lanes() const { return nullptr; }
std::unique_ptr<PredictorLanes> Predictor::do_lanes() const { return nullptr; }
std::unique_ptr<ControllerLanes> Controller::do_lanes() const { return nullptr; }
std::unique_ptr<DisturbanceLanes> Disturbance::do_lanes() const { return nullptr; }
}  // namespace delaylab
