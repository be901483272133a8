// Kahan's compensated sum, for every long sum of a run's or an analysis's
// samples: the rounding each addition loses is carried into the next.
#pragma once

#include <cmath>

namespace delaylab {

struct CompensatedSum {
  double sum = 0.0, lost = 0.0;
  void add(double x) noexcept {
    const double y = x - lost, t = sum + y;
    lost = std::isfinite(t) ? (t - sum) - y : 0.0;
    sum = t;
  }
  double total() const noexcept { return sum - lost; }
};

}  // namespace delaylab
