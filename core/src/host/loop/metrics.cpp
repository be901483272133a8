#include "metrics.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <array>
#include <initializer_list>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <tuple>
#include <utility>

namespace delaylab {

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

// Where the sums below read a run's series: one run's trace (OneRun), or
// four runs' lane-minor columns (FourRuns, LaneWorkspace). Each sum takes two
// samples at a time: t and t + 1 of one run in the two lanes of a Pair, or
// of four runs in the two LaneDoubles of a Quad. Either way each run's sums
// are the same additions in the same order, so its metrics are bit for bit
// the same however it ran.
struct OneRun {
  using P = Pair;    // samples t, t + 1
  using V = double;  // sample t
  static P splat(V x) noexcept { return Pair{x, x}; }
  static P zero() noexcept { return Pair{0.0, 0.0}; }
  static V halves(P p) noexcept { return p[0] + p[1]; }
  static P abs(P x) noexcept { return std::bit_cast<Pair>(LaneDouble::abs(std::bit_cast<LaneDouble::Half>(x))); }
  static V abs(V x) noexcept { return std::fabs(x); }
  P pair(const double* col, long t) const noexcept { return load_pair(col + t); }
  V value(const double* col, long t) const noexcept { return col[t]; }
  // a series every run shares (y*): the same as one's own here
  P shared_pair(const double* col, long t) const noexcept { return load_pair(col + t); }
  V shared_value(const double* col, long t) const noexcept { return col[t]; }
};

struct Quad {
  LaneDouble even, odd;  // samples t and t + 1 of each lane
  friend Quad operator+(Quad a, Quad b) noexcept { return {a.even + b.even, a.odd + b.odd}; }
  friend Quad operator-(Quad a, Quad b) noexcept { return {a.even - b.even, a.odd - b.odd}; }
  friend Quad operator*(Quad a, Quad b) noexcept { return {a.even * b.even, a.odd * b.odd}; }
  Quad& operator+=(Quad b) noexcept { return *this = *this + b; }
};

struct FourRuns {
  using P = Quad;
  using V = LaneDouble;
  static P splat(V x) noexcept { return {x, x}; }
  static P zero() noexcept { return {LaneDouble(0.0), LaneDouble(0.0)}; }
  static V halves(P p) noexcept { return p.even + p.odd; }
  static P abs(P x) noexcept { return {LaneDouble::abs(x.even), LaneDouble::abs(x.odd)}; }
  static V abs(V x) noexcept { return LaneDouble::abs(x); }
  P pair(const double* col, long t) const noexcept { return {value(col, t), value(col, t + 1)}; }
  V value(const double* col, long t) const noexcept { return LaneDouble::load(col + static_cast<std::size_t>(t) * lane_width); }
  P shared_pair(const double* col, long t) const noexcept { return {LaneDouble(col[t]), LaneDouble(col[t + 1])}; }
  V shared_value(const double* col, long t) const noexcept { return LaneDouble(col[t]); }
};

// Sums in blocks: each block of 256 samples summed from zero, two samples at
// a time (one in each half of a P), then added to the total, so that a sum of n
// terms is off by about (256 + n/256)·ε of its terms' magnitudes, 5e-13 at
// 10^6 samples, where one running sum drifts by up to n·ε; and the additions
// of a block stay independent vector additions, as fast as a plain loop.
// `pair_terms(t, acc)` adds the K terms of samples t and t + 1 into acc, one
// sample in each half; `value_terms(t, acc)` those of sample t alone.
template <std::size_t K, class Src, class PairTerms, class ValueTerms>
std::array<typename Src::V, K> blocked_sums(long from, long to, PairTerms pair_terms, ValueTerms value_terms) {
  using P = typename Src::P;
  using V = typename Src::V;
  constexpr long block = 256;
  std::array<P, K> total;
  total.fill(Src::zero());
  long t = from;
  while (t + 1 < to) {
    std::array<P, K> part;
    part.fill(Src::zero());
    for (const long end = std::min(to - 1, t + block); t < end; t += 2) pair_terms(t, part);
    for (std::size_t k = 0; k < K; ++k) total[k] += part[k];
  }
  std::array<V, K> out;
  for (std::size_t k = 0; k < K; ++k) out[k] = Src::halves(total[k]);
  if (t < to) {
    std::array<V, K> last;
    last.fill(V(0.0));
    value_terms(t, last);
    for (std::size_t k = 0; k < K; ++k) out[k] += last[k];
  }
  return out;
}

// One series' moments over [from, to), by two passes (issue 23 §4): the mean
// first, then Σ(x − x̄)² with its correction −(Σ(x − x̄))²/n, so that a
// persistent mean far from the first value (a set point, a load) does not
// cancel the variance away, as Σx²/n − x̄² and its shifted form did (7e-8
// relative at 10^6 samples).
struct Moments {
  double mean = nan, variance = nan;
  double sum_abs = nan, sum_squares = nan;  // Σ|x|, Σx², where asked for
};

double two_pass_variance(double deviations, double squares, long count) noexcept {
  const double n = static_cast<double>(count);
  return std::max(0.0, (squares - deviations * (deviations / n)) / n);
}

// The same two passes in long double, whose exponent reaches past any sum of
// doubles: only for a series whose double sums overflowed (|x| up to the
// divergence bound, 1e300 say). What is past the largest double is then +∞,
// and the rest exact: never the 0 or NaN that ∞ − ∞ made (issue 24 §5).
template <class ValueAt>
Moments extended_moments(long from, long to, ValueAt value) {
  static_assert(std::numeric_limits<long double>::max_exponent > std::numeric_limits<double>::max_exponent,
                "the fallback needs a wider exponent than double's");
  long double sum = 0, sum_abs = 0, sum_squares = 0;
  for (long t = from; t < to; ++t) {
    const long double x = value(t);
    sum += x;
    sum_abs += x < 0 ? -x : x;
    sum_squares += x * x;
  }
  const long double n = static_cast<long double>(to - from), mean = sum / n;
  long double deviations = 0;
  for (long t = from; t < to; ++t) deviations += (value(t) - mean) * (value(t) - mean);
  return {static_cast<double>(mean), static_cast<double>(deviations / n), static_cast<double>(sum_abs),
          static_cast<double>(sum_squares)};
}

bool all_finite(std::initializer_list<double> xs) noexcept {
  return std::all_of(xs.begin(), xs.end(), [](double x) { return std::isfinite(x); });
}

// The two passes' sums of one series x(t), t in [from, to) (`pair(t)`
// gives x(t) and x(t + 1), `value(t)` x(t)): its mean, Σ(x − x̄) and
// Σ(x − x̄)², as V (one run's double, or four runs' LaneDouble).
template <class V>
struct SeriesSums {
  long count = 0;
  V mean{}, dev{}, sq{};
};

template <class Src, class PairAt, class ValueAt>
SeriesSums<typename Src::V> series_sums(long from, long to, PairAt pair, ValueAt value) {
  using V = typename Src::V;
  SeriesSums<V> m;
  if (to <= from) return m;
  m.count = to - from;
  const auto [sum] = blocked_sums<1, Src>(
      from, to, [&](long t, auto& acc) { acc[0] += pair(t); }, [&](long t, auto& acc) { acc[0] += value(t); });
  m.mean = sum / static_cast<double>(to - from);
  const auto mean = Src::splat(m.mean);
  const auto [dev, sq] = blocked_sums<2, Src>(
      from, to,
      [&](long t, auto& acc) {
        const auto c = pair(t) - mean;
        acc[0] += c;
        acc[1] += c * c;
      },
      [&](long t, auto& acc) {
        const V c = value(t) - m.mean;
        acc[0] += c;
        acc[1] += c * c;
      });
  m.dev = dev;
  m.sq = sq;
  return m;
}

// Mean and variance from the sums; NaN for an empty range. `extended()`
// gives the long double passes' Moments, for a series whose double sums
// overflowed. A series holding a NaN or ±∞ keeps it (the long double
// passes give NaN or ∞ as well).
template <class Extended>
Moments moments_of(const SeriesSums<double>& s, Extended extended) {
  Moments m;
  if (s.count == 0) return m;
  m.mean = s.mean;
  m.variance = two_pass_variance(s.dev, s.sq, s.count);
  if (!all_finite({s.mean, s.dev, s.sq})) m = extended();
  return m;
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

// A run's series, as the sums read them: y, y_true, u and ŷ(t+d|t) (one
// run's, or four runs' lane-minor) and y*, shared.
struct Series {
  const double *y, *yt, *u, *yhat, *sp;
};

// Every sum of a run's metrics over the window [a, b) (b > a), two passes:
// V is one run's double or four runs' LaneDouble.
template <class V>
struct MetricSums {
  std::array<V, 5> first;   // Σe, Σ|e|, Σe², Σe_true, Σu
  std::array<V, 6> second;  // Σ(e − ē), Σ(e − ē)², the same for e_true and u
  V e_mean, et_mean, u_mean;
  SeriesSums<V> du, pred, off;
};

template <class Src>
MetricSums<typename Src::V> metric_sums(const Src& src, const Series& x, long a, long b, const MetricsWindow& w) {
  using V = typename Src::V;
  const double *y = x.y, *yt = x.yt, *sp = x.sp, *u = x.u, *yhat = x.yhat;
  const int d = w.delay;
  MetricSums<V> r;
  // e, |e|, e², e_true and u share [a, b) and their loads: one loop a pass
  // (series_sums, above). du needs u(t − 1) and pred keeps t + d inside the
  // window: two passes each, over their own ranges.
  const long n = b - a;
  r.first = blocked_sums<5, Src>(
      a, b,
      [&](long i, auto& acc) {
        const auto s = src.shared_pair(sp, i), err = src.pair(y, i) - s;
        acc[0] += err;
        acc[1] += Src::abs(err);
        acc[2] += err * err;
        acc[3] += src.pair(yt, i) - s;
        acc[4] += src.pair(u, i);
      },
      [&](long i, auto& acc) {
        const V s = src.shared_value(sp, i), err = src.value(y, i) - s;
        acc[0] += err;
        acc[1] += Src::abs(err);
        acc[2] += err * err;
        acc[3] += src.value(yt, i) - s;
        acc[4] += src.value(u, i);
      });
  r.e_mean = r.first[0] / double(n);
  r.et_mean = r.first[3] / double(n);
  r.u_mean = r.first[4] / double(n);
  const auto me = Src::splat(r.e_mean), met = Src::splat(r.et_mean), mu = Src::splat(r.u_mean);
  r.second = blocked_sums<6, Src>(
      a, b,
      [&](long i, auto& acc) {
        const auto s = src.shared_pair(sp, i), ce = src.pair(y, i) - s - me, ct = src.pair(yt, i) - s - met,
                   cu = src.pair(u, i) - mu;
        acc[0] += ce;
        acc[1] += ce * ce;
        acc[2] += ct;
        acc[3] += ct * ct;
        acc[4] += cu;
        acc[5] += cu * cu;
      },
      [&](long i, auto& acc) {
        const V s = src.shared_value(sp, i), ce = src.value(y, i) - s - r.e_mean, ct = src.value(yt, i) - s - r.et_mean,
                cu = src.value(u, i) - r.u_mean;
        acc[0] += ce;
        acc[1] += ce * ce;
        acc[2] += ct;
        acc[3] += ct * ct;
        acc[4] += cu;
        acc[5] += cu * cu;
      });
  r.du = series_sums<Src>(
      std::max<long>(a, 1), b, [&](long i) { return src.pair(u, i) - src.pair(u, i - 1); },
      [&](long i) { return src.value(u, i) - src.value(u, i - 1); });
  r.pred = series_sums<Src>(
      a, b - d, [&](long i) { return src.pair(y, i + d) - src.pair(yhat, i); },
      [&](long i) { return src.value(y, i + d) - src.value(yhat, i); });
  const long n_off = std::min<long>(w.offset_samples, b - a);
  r.off = series_sums<Src>(
      b - n_off, b, [&](long i) { return src.shared_pair(sp, i) - src.pair(y, i); },
      [&](long i) { return src.shared_value(sp, i) - src.value(y, i); });
  return r;
}

// Lane k's sums of four runs' as one run's.
MetricSums<double> lane_of(const MetricSums<LaneDouble>& s, std::size_t k) {
  MetricSums<double> r;
  for (std::size_t j = 0; j < r.first.size(); ++j) r.first[j] = s.first[j][k];
  for (std::size_t j = 0; j < r.second.size(); ++j) r.second[j] = s.second[j][k];
  r.e_mean = s.e_mean[k], r.et_mean = s.et_mean[k], r.u_mean = s.u_mean[k];
  const auto series = [k](const SeriesSums<LaneDouble>& x) {
    return SeriesSums<double>{x.count, x.mean[k], x.dev[k], x.sq[k]};
  };
  r.du = series(s.du), r.pred = series(s.pred), r.off = series(s.off);
  return r;
}

// The first set-point step inside the window [a, b): its sample, or b.
long first_step(const double* sp, long a, long b) noexcept {
  for (long i = std::max<long>(a, 1); i < b; ++i)
    if (sp[i] != sp[i - 1]) return i;
  return b;
}

// The run's metrics from its sums. The run's series `x` are read for the
// long double passes of a series whose double sums overflowed, and y_true
// for the step response; a series `x` does not hold (nullptr) cannot be
// summed again, and then there are no metrics (nullopt): the caller gives
// the run's whole trace. `step` is first_step(x.sp, a, b). Indices below
// follow metric_names().
std::optional<Metrics> metrics_of(const MetricSums<double>& s, const Series& x, long a, long b, long step,
                                  const MetricsWindow& w) {
  const double *y = x.y, *yt = x.yt, *sp = x.sp, *u = x.u, *yhat = x.yhat;
  const int d = w.delay;
  const long n = b - a;
  bool missing = false;  // a long double pass needed a series x does not hold
  const auto extended = [&](std::initializer_list<const double*> needs, long from, long to, auto value) {
    for (const double* series : needs)
      if (series == nullptr) {
        missing = true;
        return Moments{};
      }
    return extended_moments(from, to, value);
  };
  Moments e, et, uu;
  e.mean = s.e_mean;
  e.sum_abs = s.first[1];
  e.sum_squares = s.first[2];
  et.mean = s.et_mean;
  uu.mean = s.u_mean;
  e.variance = two_pass_variance(s.second[0], s.second[1], n);
  et.variance = two_pass_variance(s.second[2], s.second[3], n);
  uu.variance = two_pass_variance(s.second[4], s.second[5], n);
  if (!all_finite({s.first[0], s.first[1], s.first[2], s.second[0], s.second[1]}))
    e = extended({y}, a, b, [&](long i) { return y[i] - sp[i]; });
  if (!all_finite({s.first[3], s.second[2], s.second[3]}))
    et = extended({yt}, a, b, [&](long i) { return yt[i] - sp[i]; });
  if (!all_finite({s.first[4], s.second[4], s.second[5]})) uu = extended({u}, a, b, [&](long i) { return u[i]; });
  const Moments du = moments_of(
      s.du, [&] { return extended({u}, std::max<long>(a, 1), b, [&](long i) { return u[i] - u[i - 1]; }); });
  const Moments pred =
      moments_of(s.pred, [&] { return extended({y, yhat}, a, b - d, [&](long i) { return y[i + d] - yhat[i]; }); });
  const long n_off = std::min<long>(w.offset_samples, b - a);
  const Moments off = moments_of(s.off, [&] { return extended({y}, b - n_off, b, [&](long i) { return sp[i] - y[i]; }); });
  if (step < b && yt == nullptr) missing = true;
  if (missing) return std::nullopt;

  Metrics m;
  m[std::size_t{0}] = e.variance;
  m[std::size_t{1}] = et.variance;
  m[std::size_t{2}] = e.sum_abs;
  m[std::size_t{3}] = e.sum_squares;
  m[std::size_t{4}] = off.mean;
  m[std::size_t{5}] = uu.variance;
  m[std::size_t{6}] = du.variance;
  m[std::size_t{7}] = pred.variance;
  m[std::size_t{8}] = pred.mean;
  if (step < b) std::tie(m[std::size_t{9}], m[std::size_t{10}]) = step_response(yt, sp, step, b);
  return m;
}
}  // namespace

Metrics compute_metrics(const Trace& tr, const MetricsWindow& w) {
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, tr.samples);
  if (b <= a) return Metrics();
  // by index, not name: the lookups (or a check of the names) took 5–8% of
  // the time of a run's metrics
  assert(tr.has_engine_layout());
  const Series x{tr.columns[Trace::c_y].data(), tr.columns[Trace::c_y_true].data(), tr.columns[Trace::c_u].data(),
                 tr.columns[Trace::c_yhat].data(), tr.columns[Trace::c_y_sp].data()};
  return *metrics_of(metric_sums(OneRun{}, x, a, b, w), x, a, b, first_step(x.sp, a, b), w);  // x holds every series
}

std::array<Metrics, lane_width> compute_metrics(const LaneWorkspace& lanes, const MetricsWindow& w) {
  std::array<Metrics, lane_width> out;
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, lanes.samples());
  if (b <= a) return out;
  const Series four{lanes.column(Trace::c_y), lanes.column(Trace::c_y_true), lanes.column(Trace::c_u),
                    lanes.column(Trace::c_yhat), lanes.setpoint()};
  const MetricSums<LaneDouble> sums = metric_sums(FourRuns{}, four, a, b, w);
  // Each run's metrics from its lane of the sums. A run's y_true on its
  // own, for the step response, only when the window has a step; a run whose
  // sums need a series summed again gets its trace made (LaneWorkspace::trace).
  const long step = first_step(lanes.setpoint(), a, b);  // the same in every lane
  thread_local std::vector<double> own;
  if (step < b) own.resize(static_cast<std::size_t>(b));
  for (std::size_t k = 0; k < lane_width; ++k) {
    const double* y_true = nullptr;  // y_true[t] for t in [a, b)
    if (step < b) {
      const double* from = lanes.column(Trace::c_y_true) + k;
      for (long t = a; t < b; ++t) own[static_cast<std::size_t>(t)] = from[static_cast<std::size_t>(t) * lane_width];
      y_true = own.data();
    }
    const Series own_series{nullptr, y_true, nullptr, nullptr, lanes.setpoint()};
    const std::optional<Metrics> m = metrics_of(lane_of(sums, k), own_series, a, b, step, w);
    out[k] = m ? *m : compute_metrics(lanes.trace(k), w);
  }
  return out;
}

}  // namespace delaylab
