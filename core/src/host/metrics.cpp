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

// Mean and population variance of f(t) over t in [a, b) in one pass:
// Σ(x − k) and Σ(x − k)² with k = f(a), so that Σx² − (Σx)²/n does not
// cancel (the shifted-data algorithm), and Σ|x|. The sums run in four
// interleaved lanes, independent add chains that do not wait on each other:
// a grid computes these for every run.
struct Moments {
  double shift = 0.0, s = 0.0, s2 = 0.0, abs_sum = 0.0;
  long n = 0;
  double mean() const noexcept { return n ? shift + s / double(n) : nan; }
  double variance() const noexcept { return n ? std::max(0.0, (s2 - s * s / double(n)) / double(n)) : nan; }
  double sum_of_squares() const noexcept { return s2 + shift * (2.0 * s + double(n) * shift); }
};

template <class F>
Moments moments(long a, long b, F f) {
  Moments m;
  if (b <= a) return m;
  m.shift = f(a);
  m.n = b - a;
  double s[4] = {}, s2[4] = {}, sa[4] = {};
  long t = a;
  for (; t + 4 <= b; t += 4)
    for (int j = 0; j < 4; ++j) {
      const double x = f(t + j);
      sa[j] += std::fabs(x);
      s[j] += x - m.shift;
      s2[j] += (x - m.shift) * (x - m.shift);
    }
  for (int j = 0; t < b; ++t, ++j) {
    const double x = f(t);
    sa[j] += std::fabs(x);
    s[j] += x - m.shift;
    s2[j] += (x - m.shift) * (x - m.shift);
  }
  m.s = (s[0] + s[1]) + (s[2] + s[3]);
  m.s2 = (s2[0] + s2[1]) + (s2[2] + s2[3]);
  m.abs_sum = (sa[0] + sa[1]) + (sa[2] + sa[3]);
  return m;
}
}  // namespace

// Indices below follow metric_names().
Metrics compute_metrics(const Trace& tr, const MetricsWindow& w) {
  Metrics m;
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, tr.samples);
  if (b <= a) return m;
  const double* y = tr.column("y").data();
  const double* yt = tr.column("y_true").data();
  const double* sp = tr.column("y_sp").data();
  const double* u = tr.column("u").data();
  const double* yhat = tr.column("yhat").data();
  const int d = w.delay;

  const Moments e = moments(a, b, [&](long t) { return y[t] - sp[t]; });
  m[std::size_t{0}] = e.variance();
  m[std::size_t{1}] = moments(a, b, [&](long t) { return yt[t] - sp[t]; }).variance();
  m[std::size_t{2}] = e.abs_sum;
  m[std::size_t{3}] = e.sum_of_squares();
  const long n_off = std::min<long>(w.offset_samples, b - a);
  double off = 0.0;
  for (long t = b - n_off; t < b; ++t) off += sp[t] - y[t];
  m[std::size_t{4}] = off / static_cast<double>(n_off);
  m[std::size_t{5}] = moments(a, b, [&](long t) { return u[t]; }).variance();
  m[std::size_t{6}] = moments(std::max<long>(a, 1), b, [&](long t) { return u[t] - u[t - 1]; }).variance();
  const Moments pred = moments(a, b - d, [&](long t) { return y[t + d] - yhat[t]; });  // t + d in the window
  m[std::size_t{7}] = pred.variance();
  m[std::size_t{8}] = pred.mean();

  // first set-point step inside the window
  for (long t = std::max<long>(a, 1); t < b; ++t) {
    const double step = sp[t] - sp[t - 1];
    if (step == 0.0) continue;
    const double target = sp[t], dir = step > 0 ? 1.0 : -1.0;
    long next = b;  // until the next set-point change
    for (long k = t + 1; k < b; ++k)
      if (sp[k] != target) {
        next = k;
        break;
      }
    double worst = 0.0;
    long settled = t;
    for (long k = t; k < next; ++k) {
      worst = std::max(worst, (yt[k] - target) * dir);
      if (std::fabs(yt[k] - target) > 0.05 * std::fabs(step)) settled = k + 1;
    }
    m[std::size_t{9}] = worst / std::fabs(step);
    m[std::size_t{10}] = settled < next ? static_cast<double>(settled - t) : nan;
    break;
  }
  return m;
}

}  // namespace delaylab
