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

Predictor::Predictor(int delay, std::vector<std::string> extra_signals)
    : yhat_(static_cast<std::size_t>(delay < 0 ? 0 : delay) + 1, std::numeric_limits<double>::quiet_NaN()),
      extra_(extra_signals.size(), 0.0),
      extra_names_(std::move(extra_signals)),
      prediction_{yhat_, extra_},
      yhat_out_(yhat_),
      extra_out_(extra_) {
  if (delay < 0) throw ParamError("delay", "the delay d must be ≥ 0 samples");
}

}  // namespace delaylab

namespace delaylab {
PluginBase::~PluginBase() = default;
bool PluginBase::do_restart(const RandomStream&) { return false; }
Error::~Error() = default;
}  // namespace delaylab
