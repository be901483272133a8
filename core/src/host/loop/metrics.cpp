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

// |x| in each lane: the sign bit cleared, one instruction and no compare
Pair abs_pair(Pair x) noexcept {
  constexpr std::int64_t magnitude = std::numeric_limits<std::int64_t>::max();
  return std::bit_cast<Pair>(std::bit_cast<PairBits>(x) & PairBits{magnitude, magnitude});
}

// Sums in blocks: each block of 256 samples summed from zero, two samples at
// a time (one in each lane), then added to the total, so that a sum of n
// terms is off by about (256 + n/256)·ε of its terms' magnitudes, 5e-13 at
// 10^6 samples, where one running sum drifts by up to n·ε; and the additions
// of a block stay independent vector additions, as fast as a plain loop.
// `pair_terms(t, acc)` adds the K terms of samples t and t + 1 into acc, one
// sample in each lane; `value_terms(t, acc)` those of sample t alone.
template <std::size_t K, class PairTerms, class ValueTerms>
std::array<double, K> blocked_sums(long from, long to, PairTerms pair_terms, ValueTerms value_terms) {
  constexpr long block = 256;
  std::array<Pair, K> total;
  total.fill(Pair{0.0, 0.0});
  long t = from;
  while (t + 1 < to) {
    std::array<Pair, K> part;
    part.fill(Pair{0.0, 0.0});
    for (const long end = std::min(to - 1, t + block); t < end; t += 2) pair_terms(t, part);
    for (std::size_t k = 0; k < K; ++k) total[k] += part[k];
  }
  std::array<double, K> out;
  for (std::size_t k = 0; k < K; ++k) out[k] = total[k][0] + total[k][1];
  if (t < to) {
    std::array<double, K> last;
    last.fill(0.0);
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

// x(t) for t in [from, to) (`pair(t)` gives x(t) and x(t + 1), `value(t)`
// x(t)): its mean and variance; NaN for an empty range. A series holding a
// NaN or ±∞ keeps it (the long double passes give NaN or ∞ as well).
template <class PairAt, class ValueAt>
Moments moments_of(long from, long to, PairAt pair, ValueAt value) {
  Moments m;
  if (to <= from) return m;
  const auto [sum] = blocked_sums<1>(
      from, to, [&](long t, auto& acc) { acc[0] += pair(t); }, [&](long t, auto& acc) { acc[0] += value(t); });
  m.mean = sum / static_cast<double>(to - from);
  const Pair mean = splat(m.mean);
  const auto [dev, sq] = blocked_sums<2>(
      from, to,
      [&](long t, auto& acc) {
        const Pair c = pair(t) - mean;
        acc[0] += c;
        acc[1] += c * c;
      },
      [&](long t, auto& acc) {
        const double c = value(t) - m.mean;
        acc[0] += c;
        acc[1] += c * c;
      });
  m.variance = two_pass_variance(dev, sq, to - from);
  if (!all_finite({m.mean, dev, sq})) m = extended_moments(from, to, value);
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

  // e, |e|, e², e_true and u share [a, b) and their loads: one loop a pass
  // (Moments, above). du needs u(t − 1) and pred keeps t + d inside the
  // window: two passes each, over their own ranges.
  const long n = b - a;
  const auto first = blocked_sums<5>(
      a, b,
      [&](long i, auto& acc) {
        const Pair s = load_pair(sp + i), err = load_pair(y + i) - s;
        acc[0] += err;
        acc[1] += abs_pair(err);
        acc[2] += err * err;
        acc[3] += load_pair(yt + i) - s;
        acc[4] += load_pair(u + i);
      },
      [&](long i, auto& acc) {
        const double err = y[i] - sp[i];
        acc[0] += err;
        acc[1] += std::fabs(err);
        acc[2] += err * err;
        acc[3] += yt[i] - sp[i];
        acc[4] += u[i];
      });
  Moments e, et, uu;
  e.mean = first[0] / double(n);
  e.sum_abs = first[1];
  e.sum_squares = first[2];
  et.mean = first[3] / double(n);
  uu.mean = first[4] / double(n);
  const Pair me = splat(e.mean), met = splat(et.mean), mu = splat(uu.mean);
  const auto second = blocked_sums<6>(
      a, b,
      [&](long i, auto& acc) {
        const Pair s = load_pair(sp + i), ce = load_pair(y + i) - s - me, ct = load_pair(yt + i) - s - met,
                   cu = load_pair(u + i) - mu;
        acc[0] += ce;
        acc[1] += ce * ce;
        acc[2] += ct;
        acc[3] += ct * ct;
        acc[4] += cu;
        acc[5] += cu * cu;
      },
      [&](long i, auto& acc) {
        const double ce = y[i] - sp[i] - e.mean, ct = yt[i] - sp[i] - et.mean, cu = u[i] - uu.mean;
        acc[0] += ce;
        acc[1] += ce * ce;
        acc[2] += ct;
        acc[3] += ct * ct;
        acc[4] += cu;
        acc[5] += cu * cu;
      });
  e.variance = two_pass_variance(second[0], second[1], n);
  et.variance = two_pass_variance(second[2], second[3], n);
  uu.variance = two_pass_variance(second[4], second[5], n);
  if (!all_finite({first[0], first[1], first[2], second[0], second[1]}))
    e = extended_moments(a, b, [&](long i) { return y[i] - sp[i]; });
  if (!all_finite({first[3], second[2], second[3]})) et = extended_moments(a, b, [&](long i) { return yt[i] - sp[i]; });
  if (!all_finite({first[4], second[4], second[5]})) uu = extended_moments(a, b, [&](long i) { return u[i]; });
  const Moments du = moments_of(
      std::max<long>(a, 1), b, [&](long i) { return load_pair(u + i) - load_pair(u + i - 1); },
      [&](long i) { return u[i] - u[i - 1]; });
  const Moments pred = moments_of(
      a, b - d, [&](long i) { return load_pair(y + i + d) - load_pair(yhat + i); },
      [&](long i) { return y[i + d] - yhat[i]; });
  const long n_off = std::min<long>(w.offset_samples, b - a);
  const Moments off = moments_of(
      b - n_off, b, [&](long i) { return load_pair(sp + i) - load_pair(y + i); }, [&](long i) { return sp[i] - y[i]; });

  m[std::size_t{0}] = e.variance;
  m[std::size_t{1}] = et.variance;
  m[std::size_t{2}] = e.sum_abs;
  m[std::size_t{3}] = e.sum_squares;
  m[std::size_t{4}] = off.mean;
  m[std::size_t{5}] = uu.variance;
  m[std::size_t{6}] = du.variance;
  m[std::size_t{7}] = pred.variance;
  m[std::size_t{8}] = pred.mean;

  // the first set-point step inside the window
  for (long i = std::max<long>(a, 1); i < b; ++i)
    if (sp[i] != sp[i - 1]) {
      std::tie(m[std::size_t{9}], m[std::size_t{10}]) = step_response(yt, sp, i, b);
      break;
    }
  return m;
}

}  // namespace delaylab
