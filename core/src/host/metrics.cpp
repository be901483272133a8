#include "metrics.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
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

// Two doubles in one register (a GCC and Clang vector extension): the main
// loop below takes two samples at a time, one in each lane, so that each
// running sum is one vector addition per two samples. Sums in strict order
// would be two dependent scalar additions, and a grid computes metrics for
// every run.
using Pair = double __attribute__((vector_size(16)));

Pair load_pair(const double* p) noexcept {
  Pair v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Mean and population variance of a series from Σ(x − k) and Σ(x − k)²
// with k its first value, so that Σx² − (Σx)²/n does not cancel (the
// shifted-data algorithm); the sums in two lanes, added at the end.
struct Moments {
  double shift = 0.0;
  Pair s = {0.0, 0.0}, s2 = {0.0, 0.0};
  long n = 0;
  // Over [from, to): the first value, and the count, known in advance.
  void start(long from, long to, double first) noexcept {
    if (to <= from) return;
    shift = first;
    n = to - from;
  }
  void add(double x) noexcept {  // into lane 0
    const double c = x - shift;
    s[0] += c;
    s2[0] += c * c;
  }
  void add(Pair x) noexcept {  // one value into each lane
    const Pair c = x - shift;
    s += c;
    s2 += c * c;
  }
  double sum() const noexcept { return s[0] + s[1]; }
  double sum2() const noexcept { return s2[0] + s2[1]; }
  double mean() const noexcept { return n ? shift + sum() / double(n) : nan; }
  double variance() const noexcept {
    const double m = sum();
    return n ? std::max(0.0, (sum2() - m * m / double(n)) / double(n)) : nan;
  }
  double sum_of_squares() const noexcept { return sum2() + shift * (2.0 * sum() + double(n) * shift); }
};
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

  // One pass for the five series, each over its own range: du needs
  // u(t − 1), pred keeps t + d inside the window. A grid does this for every
  // run, so one pass rather than five.
  const long du_from = std::max<long>(a, 1), pred_to = b - d;
  Moments e, et, uu, du, pred;
  Pair abs_e = {0.0, 0.0};
  e.start(a, b, y[a] - sp[a]);
  et.start(a, b, yt[a] - sp[a]);
  uu.start(a, b, u[a]);
  if (du_from < b) du.start(du_from, b, u[du_from] - u[du_from - 1]);
  if (a < pred_to) pred.start(a, pred_to, y[a + d] - yhat[a]);
  const auto common = [&](long t) {
    const double err = y[t] - sp[t];
    e.add(err);
    abs_e[0] += std::fabs(err);
    et.add(yt[t] - sp[t]);
    uu.add(u[t]);
  };
  // [a, b) = [a, lo) ∪ [lo, hi) ∪ [hi, b), with both du and pred defined on [lo, hi)
  const long lo = std::min(du_from, b), hi = std::max(lo, std::min(pred_to, b));
  for (long t = a; t < lo; ++t) {
    common(t);
    if (t < pred_to) pred.add(y[t + d] - yhat[t]);
  }
  long mid = lo;
  for (; mid + 1 < hi; mid += 2) {  // samples mid and mid + 1, one in each lane
    const Pair err = load_pair(y + mid) - load_pair(sp + mid);
    e.add(err);
    abs_e += err < 0.0 ? -err : err;
    et.add(load_pair(yt + mid) - load_pair(sp + mid));
    uu.add(load_pair(u + mid));
    du.add(load_pair(u + mid) - load_pair(u + mid - 1));
    pred.add(load_pair(y + mid + d) - load_pair(yhat + mid));
  }
  if (mid < hi) {
    common(mid);
    du.add(u[mid] - u[mid - 1]);
    pred.add(y[mid + d] - yhat[mid]);
  }
  for (long t = hi; t < b; ++t) {
    common(t);
    if (t >= du_from) du.add(u[t] - u[t - 1]);
  }
  m[std::size_t{0}] = e.variance();
  m[std::size_t{1}] = et.variance();
  m[std::size_t{2}] = abs_e[0] + abs_e[1];
  m[std::size_t{3}] = e.sum_of_squares();
  const long n_off = std::min<long>(w.offset_samples, b - a);
  double off = 0.0;
  for (long t = b - n_off; t < b; ++t) off += sp[t] - y[t];
  m[std::size_t{4}] = off / static_cast<double>(n_off);
  m[std::size_t{5}] = uu.variance();
  m[std::size_t{6}] = du.variance();
  m[std::size_t{7}] = pred.variance();
  m[std::size_t{8}] = pred.mean();

  // first set-point step inside the window, followed until the next change
  for (long t = std::max<long>(a, 1); t < b; ++t) {
    const double step = sp[t] - sp[t - 1];
    if (step == 0.0) continue;
    const double target = sp[t], dir = step > 0 ? 1.0 : -1.0, band = 0.05 * std::fabs(step);
    double worst = 0.0;
    long settled = t, k = t;
    for (; k < b && sp[k] == target; ++k) {
      const double dev = yt[k] - target;
      worst = std::max(worst, dev * dir);
      if (std::fabs(dev) > band) settled = k + 1;
    }
    m[std::size_t{9}] = worst / std::fabs(step);
    m[std::size_t{10}] = settled < k ? static_cast<double>(settled - t) : nan;
    break;
  }
  return m;
}

}  // namespace delaylab
