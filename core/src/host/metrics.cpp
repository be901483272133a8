#include "metrics.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <tuple>
#include <utility>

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

// Two doubles in one register (a GCC and Clang vector extension): the loops
// below take two samples at a time, one in each lane, so that each running
// sum is one vector addition per two samples. Sums in strict order would be
// two dependent scalar additions, and a grid computes metrics for every run.
using Pair = double __attribute__((vector_size(16)));
using PairBits = std::int64_t __attribute__((vector_size(16)));

Pair load_pair(const double* p) noexcept {
  Pair v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

Pair splat(double x) noexcept { return Pair{x, x}; }

// |x| in each lane: the sign bit cleared, one instruction and no compare
Pair abs_pair(Pair x) noexcept {
  constexpr std::int64_t magnitude = std::numeric_limits<std::int64_t>::max();
  return std::bit_cast<Pair>(std::bit_cast<PairBits>(x) & PairBits{magnitude, magnitude});
}

// Mean and population variance of a series from Σ(x − k) and Σ(x − k)²
// with k its first value, so that Σx² − (Σx)²/n does not cancel (the
// shifted-data algorithm); the sums in two lanes, added at the end.
struct Moments {
  Pair shift = {0.0, 0.0};
  Pair s = {0.0, 0.0}, s2 = {0.0, 0.0};
  long n = 0;
  // Over [from, to): the first value, and the count, known in advance.
  void start(long from, long to, double first) noexcept {
    if (to <= from) return;
    shift = splat(first);
    n = to - from;
  }
  void add(double x) noexcept {  // into lane 0
    const double c = x - shift[0];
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
  double mean() const noexcept { return n ? shift[0] + sum() / double(n) : nan; }
  // +∞ when the sums overflowed: a run whose values grew past what a double
  // holds has no finite variance (std::max(0, NaN) would say 0)
  double variance() const noexcept {
    const double m = sum(), m2 = sum2();
    if (!n) return nan;
    if (!std::isfinite(m) || !std::isfinite(m2)) return std::numeric_limits<double>::infinity();
    return std::max(0.0, (m2 - m * m / double(n)) / double(n));
  }
  double sum_of_squares() const noexcept {
    const double k = shift[0];
    return sum2() + k * (2.0 * sum() + double(n) * k);
  }
};

// x(t) for t in [from, to) into m, two samples at a time (`pair(t)` gives
// x(t) and x(t + 1)), the last one alone when the count is odd.
template <class PairAt, class ValueAt>
void accumulate(Moments& m, long from, long to, PairAt pair, ValueAt value) {
  if (to <= from) return;
  m.start(from, to, value(from));
  long t = from;
  for (; t + 1 < to; t += 2) m.add(pair(t));
  if (t < to) m.add(value(t));
}

// After the set-point step at t (sp[t] ≠ sp[t − 1]), over the samples up
// to the next change or the window's end b: the largest excursion of y_true
// beyond the new set point, as a fraction of the step, and the samples until
// y_true stays within 5% of the step (NaN if it never does).
std::pair<double, double> step_response(const double* yt, const double* sp, long t, long b) {
  const double target = sp[t], step = target - sp[t - 1];
  const double dir = step > 0 ? 1.0 : -1.0, band = 0.05 * std::fabs(step);
  // the largest excursion over the segment [t, k) where the set point holds:
  // four samples at a time in two pairs of lanes (each maximum waits on the
  // one before it), then one by one
  const Pair target2 = splat(target), dir2 = splat(dir);
  Pair worst01 = {0.0, 0.0}, worst23 = {0.0, 0.0};
  long k = t;
  for (; k + 3 < b; k += 4) {
    const PairBits changed = (load_pair(sp + k) != target2) | (load_pair(sp + k + 2) != target2);
    if (changed[0] | changed[1]) break;
    const Pair x01 = (load_pair(yt + k) - target2) * dir2, x23 = (load_pair(yt + k + 2) - target2) * dir2;
    worst01 = x01 > worst01 ? x01 : worst01;
    worst23 = x23 > worst23 ? x23 : worst23;
  }
  double worst = std::max(std::max(worst01[0], worst01[1]), std::max(worst23[0], worst23[1]));
  for (; k < b && sp[k] == target; ++k) worst = std::max(worst, (yt[k] - target) * dir);
  // settled after the last sample outside the band: found from the end,
  // where a settled response has few samples to look at
  long settled = k;
  while (settled > t && !(std::fabs(yt[settled - 1] - target) > band)) --settled;
  return {worst / std::fabs(step), settled < k ? static_cast<double>(settled - t) : nan};
}
}  // namespace

// Indices below follow metric_names().
Metrics compute_metrics(const Trace& tr, const MetricsWindow& w) {
  Metrics m;
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, tr.samples);
  if (b <= a) return m;
  // by index, not name: the lookups (or a check of the names) took 5–8% of
  // the time of a run's metrics
  assert(tr.has_engine_layout());
  const double* y = tr.columns[Trace::c_y].data();
  const double* yt = tr.columns[Trace::c_y_true].data();
  const double* sp = tr.columns[Trace::c_y_sp].data();
  const double* u = tr.columns[Trace::c_u].data();
  const double* yhat = tr.columns[Trace::c_yhat].data();
  const int d = w.delay;

  // e, |e|, e_true and u share [a, b) and their loads: one loop. du needs
  // u(t − 1) and pred keeps t + d inside the window: a loop each, over its
  // own range. (One loop for all five needs more registers than there are,
  // and its spills cost more than the second pass over u.)
  Moments e, et, uu, du, pred;
  Pair abs_e = {0.0, 0.0};
  e.start(a, b, y[a] - sp[a]);
  et.start(a, b, yt[a] - sp[a]);
  uu.start(a, b, u[a]);
  long t = a;
  for (; t + 1 < b; t += 2) {
    const Pair s = load_pair(sp + t), err = load_pair(y + t) - s;
    e.add(err);
    abs_e += abs_pair(err);
    et.add(load_pair(yt + t) - s);
    uu.add(load_pair(u + t));
  }
  if (t < b) {
    const double err = y[t] - sp[t];
    e.add(err);
    abs_e[0] += std::fabs(err);
    et.add(yt[t] - sp[t]);
    uu.add(u[t]);
  }
  accumulate(
      du, std::max<long>(a, 1), b, [&](long i) { return load_pair(u + i) - load_pair(u + i - 1); },
      [&](long i) { return u[i] - u[i - 1]; });
  accumulate(
      pred, a, b - d, [&](long i) { return load_pair(y + i + d) - load_pair(yhat + i); },
      [&](long i) { return y[i + d] - yhat[i]; });

  m[std::size_t{0}] = e.variance();
  m[std::size_t{1}] = et.variance();
  m[std::size_t{2}] = abs_e[0] + abs_e[1];
  m[std::size_t{3}] = e.sum_of_squares();
  const long n_off = std::min<long>(w.offset_samples, b - a);
  double off = 0.0;
  for (long i = b - n_off; i < b; ++i) off += sp[i] - y[i];
  m[std::size_t{4}] = off / static_cast<double>(n_off);
  m[std::size_t{5}] = uu.variance();
  m[std::size_t{6}] = du.variance();
  m[std::size_t{7}] = pred.variance();
  m[std::size_t{8}] = pred.mean();

  // the first set-point step inside the window
  for (long i = std::max<long>(a, 1); i < b; ++i)
    if (sp[i] != sp[i - 1]) {
      std::tie(m[std::size_t{9}], m[std::size_t{10}]) = step_response(yt, sp, i, b);
      break;
    }
  return m;
}

}  // namespace delaylab
