#include "metrics.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <cmath>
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

namespace {
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Two-pass variance (population) of f(t) over t in [a, b).
template <class F>
double variance(long a, long b, F f) {
  if (b <= a) return nan;
  double mean = 0.0;
  for (long t = a; t < b; ++t) mean += f(t);
  mean /= static_cast<double>(b - a);
  double s = 0.0;
  for (long t = a; t < b; ++t) {
    const double d = f(t) - mean;
    s += d * d;
  }
  return s / static_cast<double>(b - a);
}
}  // namespace

// Indices below follow metric_names().
Metrics compute_metrics(const Trace& tr, const MetricsWindow& w) {
  Metrics m;
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, tr.samples);
  if (b <= a) return m;
  const auto& y = tr.column("y");
  const auto& yt = tr.column("y_true");
  const auto& sp = tr.column("y_sp");
  const auto& u = tr.column("u");
  const auto& yhat = tr.column("yhat");
  auto at = [](const std::vector<double>& v, long t) { return v[static_cast<std::size_t>(t)]; };

  m[std::size_t{0}] = variance(a, b, [&](long t) { return at(y, t) - at(sp, t); });
  m[std::size_t{1}] = variance(a, b, [&](long t) { return at(yt, t) - at(sp, t); });
  double iae = 0.0, ise = 0.0;
  for (long t = a; t < b; ++t) {
    const double e = at(y, t) - at(sp, t);
    iae += std::fabs(e);
    ise += e * e;
  }
  m[std::size_t{2}] = iae;
  m[std::size_t{3}] = ise;
  const long n_off = std::min<long>(w.offset_samples, b - a);
  double off = 0.0;
  for (long t = b - n_off; t < b; ++t) off += at(sp, t) - at(y, t);
  m[std::size_t{4}] = off / static_cast<double>(n_off);
  m[std::size_t{5}] = variance(a, b, [&](long t) { return at(u, t); });
  const long a1 = std::max<long>(a, 1);
  m[std::size_t{6}] = variance(a1, b, [&](long t) { return at(u, t) - at(u, t - 1); });
  m[std::size_t{7}] = variance(a, b - w.delay, [&](long t) { return at(y, t + w.delay) - at(yhat, t); });
  if (b - w.delay > a) {
    double bias = 0.0;
    for (long t = a; t < b - w.delay; ++t) bias += at(y, t + w.delay) - at(yhat, t);
    m[std::size_t{8}] = bias / static_cast<double>(b - w.delay - a);
  }

  // first set-point step inside the window
  for (long t = std::max<long>(a, 1); t < b; ++t) {
    const double step = at(sp, t) - at(sp, t - 1);
    if (step == 0.0) continue;
    const double target = at(sp, t), dir = step > 0 ? 1.0 : -1.0;
    long next = b;  // until the next set-point change
    for (long k = t + 1; k < b; ++k)
      if (at(sp, k) != target) {
        next = k;
        break;
      }
    double worst = 0.0;
    long settled = t;
    for (long k = t; k < next; ++k) {
      worst = std::max(worst, (at(yt, k) - target) * dir);
      if (std::fabs(at(yt, k) - target) > 0.05 * std::fabs(step)) settled = k + 1;
    }
    m[std::size_t{9}] = worst / std::fabs(step);
    m[std::size_t{10}] = settled < next ? static_cast<double>(settled - t) : nan;
    break;
  }
  return m;
}

}  // namespace delaylab
