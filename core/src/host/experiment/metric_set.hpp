// What a run is measured by: the names and values of the metrics of one run
// over the experiment's window (loop/metrics.hpp computes them from a trace;
// the exact analysis gives their expected values).
//
//   var_e        variance of e = y − y* (measured y)
//   var_e_true   the same with y_true (no measurement noise)
//   iae, ise     Σ |y − y*|, Σ (y − y*)² (measured y)
//   offset       mean of y* − y over the window's last N samples
//   var_u        variance of u;  var_du  variance of Δu(t) = u(t) − u(t−1)
//   var_pred     variance of y(t+d) − ŷ(t+d|t), over t with t+d in the window
//   mean_pred    its mean: the prediction's bias (Eq. 26 for the KFP after a step)
//   overshoot    after the window's first set-point step: the largest excursion
//                of y_true beyond the new set point, as a fraction of the step
//   settling_time samples from that step until y_true stays within 5% of the step
// Undefined values (no step in the window) are NaN.
#pragma once

#include "config.hpp"

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

struct MetricsWindow {
  long start = 0, end = 0;  // [start, end) within the trace
  long offset_samples = 50;
  int delay = 0;            // d, for var_pred
};

// The metric names, in report order.
const std::vector<std::string>& metric_names();

// One run's metrics: a fixed array in the order of metric_names(), so a grid
// of many short runs allocates nothing per run. Undefined values are NaN.
class Metrics {
 public:
  static constexpr std::size_t count = 11;
  Metrics();
  // Throws Error for a name that is not in metric_names().
  double at(std::string_view name) const;
  double& operator[](std::string_view name);
  double operator[](std::size_t i) const noexcept { return values_[i]; }
  double& operator[](std::size_t i) noexcept { return values_[i]; }

 private:
  std::array<double, count> values_;
};

// A compensated (Kahan) sum: what rounding drops from each addition is
// carried into the next, so that 10^7 terms keep their sum to a few units of
// rounding where a plain sum drifts by up to n·ε (the expected windowed
// metrics, exact.cpp; the Monte Carlo ones sum in blocks, metrics.cpp). A sum that overflows stays ±∞ (the
// compensation of ∞ would be ∞ − ∞, a NaN); a NaN term makes it NaN.
MetricsWindow metrics_window(const Experiment& e);

}  // namespace delaylab
