// Metrics of one run (or four in lanes), computed from its trace over the experiment's window
// (the metrics themselves: experiment/metric_set.hpp).
#pragma once

#include "compensated_sum.hpp"
#include "engine.hpp"
#include "metric_set.hpp"

namespace delaylab {

// `trace` has the engine's layout (Trace::Column).
Metrics compute_metrics(const Trace& trace, const MetricsWindow& window);

// The metrics of the four runs of a run_lanes that returned true, from its
// lane-minor columns in one pass for the four: bit for bit each run's
// compute_metrics of its trace.
std::array<Metrics, lane_width> compute_metrics(const LaneWorkspace& lanes, const MetricsWindow& window);

}  // namespace delaylab
