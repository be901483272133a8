#include "metric_set.hpp"

#include <delaylab/errors.hpp>

#include <limits>

namespace delaylab {

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = {"var_e",    "var_e_true", "iae",       "ise",       "offset",
                                                 "var_u",    "var_du",     "var_pred",  "mean_pred", "overshoot",
                                                 "settling_time"};
  return names;
}
static_assert(Metrics::count == 11, "metric_names() lists Metrics::count names");

namespace {
std::size_t metric_index(std::string_view name) {
  const auto& names = metric_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return i;
  throw Error("unknown metric '" + std::string(name) + "'");
}
}  // namespace

Metrics::Metrics() { values_.fill(std::numeric_limits<double>::quiet_NaN()); }
double Metrics::at(std::string_view name) const { return values_[metric_index(name)]; }
double& Metrics::operator[](std::string_view name) { return values_[metric_index(name)]; }

MetricsWindow metrics_window(const Experiment& e) {
  return {e.metrics.start, e.metrics.end < 0 ? e.samples : e.metrics.end, e.metrics.offset_samples,
          e.design_model.delay};
}

}  // namespace delaylab
