// Metrics of one run, computed from its trace over the experiment's window
// (the metrics themselves: experiment/metric_set.hpp).
#pragma once

#include "compensated_sum.hpp"
#include "engine.hpp"
#include "metric_set.hpp"

namespace delaylab {

// `trace` has the engine's layout (Trace::Column).
Metrics compute_metrics(const Trace& trace, const MetricsWindow& window);

}  // namespace delaylab
