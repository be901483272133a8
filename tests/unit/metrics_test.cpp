// Metrics against hand-computed values on known traces.
#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

using namespace delaylab;

namespace {
Trace make(const std::vector<double>& y, const std::vector<double>& sp, const std::vector<double>& u,
           const std::vector<double>& yhat) {
  Trace t;
  t.names = {"t", "y", "y_true", "y_sp", "u", "xi", "yhat"};
  std::vector<double> ts(y.size());
  for (std::size_t i = 0; i < ts.size(); ++i) ts[i] = double(i);
  t.columns = {ts, y, y, sp, u, std::vector<double>(y.size(), 0.0), yhat};
  t.samples = static_cast<long>(y.size());
  return t;
}
}  // namespace

TEST_CASE("error metrics on a hand-made trace") {
  // e = y − y* = [1, −1, 1, −1]: mean 0, variance 1, iae 4, ise 4
  const Trace tr = make({1, 0, 3, 1}, {0, 1, 2, 2}, {0, 1, 0, 1}, {0, 0, 0, 0});
  const Metrics m = compute_metrics(tr, {0, 4, 2, 0});
  CHECK(m.at("var_e") == Approx(1.0));
  CHECK(m.at("iae") == Approx(4.0));
  CHECK(m.at("ise") == Approx(4.0));
  CHECK(m.at("offset") == Approx(0.0));        // last 2: (2−3 + 2−1)/2
  CHECK(m.at("var_u") == Approx(0.25));        // u = 0,1,0,1
  CHECK(m.at("var_du") == Approx(8.0 / 9.0));  // Δu = 1,−1,1: mean 1/3
}

TEST_CASE("offset over the last N samples, and the window") {
  const Trace tr = make({0, 0, 0.5, 0.5, 0.5}, {1, 1, 1, 1, 1}, {0, 0, 0, 0, 0}, {0, 0, 0, 0, 0});
  CHECK(compute_metrics(tr, {0, 5, 3, 0}).at("offset") == Approx(0.5));
  CHECK(compute_metrics(tr, {0, 2, 3, 0}).at("offset") == Approx(1.0));  // window [0, 2)
}

TEST_CASE("var_pred compares y(t+d) with ŷ(t+d|t)") {
  // yhat predicts y two samples ahead with errors +1, −1, +1
  const Trace tr = make({0, 0, 1, 2, 3}, {0, 0, 0, 0, 0}, {0, 0, 0, 0, 0}, {0, 3, 2, 0, 0});
  const Metrics m = compute_metrics(tr, {0, 5, 1, 2});
  // y(t+2) − ŷ = [1−0, 2−3, 3−2] = [1, −1, 1]: variance 8/9
  CHECK(m.at("var_pred") == Approx(8.0 / 9.0));
  CHECK(m.at("mean_pred") == Approx(1.0 / 3.0));  // the bias
}

TEST_CASE("overshoot and settling time after a set-point step") {
  // step to 1 at t = 1; y_true peaks at 1.2, within 5% from t = 4
  const Trace tr = make({0, 0.5, 1.2, 0.9, 1.01, 1.0, 1.0}, {0, 1, 1, 1, 1, 1, 1}, std::vector<double>(7, 0.0),
                        std::vector<double>(7, 0.0));
  const Metrics m = compute_metrics(tr, {0, 7, 2, 0});
  CHECK(m.at("overshoot") == Approx(0.2));
  CHECK(m.at("settling_time") == Approx(3.0));
  // without a step both are undefined
  const Trace flat = make({0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  CHECK(std::isnan(compute_metrics(flat, {0, 3, 1, 0}).at("overshoot")));
}

TEST_CASE("overshoot and settling time match a sample-by-sample reference for every step and window") {
  // y_true: a damped oscillation towards each new set point; the steps (up
  // and down) at every position, with the next change at every distance, so
  // that each segment has either parity and ends inside a pair or not.
  constexpr int n = 48;
  const auto reference = [](const std::vector<double>& yt, const std::vector<double>& sp, long a, long b) {
    for (long t = std::max<long>(a, 1); t < b; ++t) {
      const double step = sp[std::size_t(t)] - sp[std::size_t(t) - 1];
      if (step == 0.0) continue;
      const double target = sp[std::size_t(t)], dir = step > 0 ? 1.0 : -1.0, band = 0.05 * std::fabs(step);
      double worst = 0.0;
      long settled = t, k = t;
      for (; k < b && sp[std::size_t(k)] == target; ++k) {
        const double dev = yt[std::size_t(k)] - target;
        worst = std::max(worst, dev * dir);
        if (std::fabs(dev) > band) settled = k + 1;
      }
      return std::pair{worst / std::fabs(step), settled < k ? double(settled - t) : std::nan("")};
    }
    return std::pair{std::nan(""), std::nan("")};
  };
  int checked = 0;
  for (long at = 1; at < n; at += 3)
    for (long next : {at + 1, at + 2, at + 5, at + 6, at + 17, long(n)})
      for (double size : {1.0, -0.7}) {
        std::vector<double> sp(n), yt(n), zero(n, 0.0);
        for (int i = 0; i < n; ++i) {
          sp[std::size_t(i)] = i < at ? 0.0 : i < next ? size : 0.25;
          const double from = i < at ? 0.0 : i < next ? double(i - at) : double(i - next);
          const double level = i < at ? 0.0 : i < next ? size : 0.25;
          const double jump = i < at ? 0.0 : i < next ? size : 0.25 - size;
          yt[std::size_t(i)] = level - jump * std::exp(-0.3 * from) * std::cos(0.9 * from);
        }
        const Trace tr = make(yt, sp, zero, zero);
        for (long a : {0L, 1L, at - 1, at, at + 1})
          for (long b : {long(n), next, next + 1, at + 4}) {
            if (a < 0 || b > n || b <= a) continue;
            INFO("step at " << at << " to " << next << ", size " << size << ", window [" << a << ", " << b << ")");
            const auto [overshoot, settling] = reference(yt, sp, a, b);
            const Metrics m = compute_metrics(tr, {a, b, 5, 0});
            if (std::isnan(overshoot)) CHECK(std::isnan(m.at("overshoot")));
            else CHECK(m.at("overshoot") == overshoot);
            if (std::isnan(settling)) CHECK(std::isnan(m.at("settling_time")));
            else CHECK(m.at("settling_time") == settling);
            ++checked;
          }
      }
  CHECK(checked > 500);
}

TEST_CASE("the one-pass moments match two-pass formulas for every window and delay") {
  // Each series has its own range (du from max(start, 1), pred to end − d):
  // windows at the trace's ends, shorter than d, and of one sample included.
  constexpr int n = 40;
  std::vector<double> y(n), sp(n), u(n), yhat(n);
  for (int i = 0; i < n; ++i) {  // deterministic, irregular, with a large mean (no cancellation allowed)
    y[i] = 1e3 + std::sin(1.7 * i) + 0.1 * i;
    sp[i] = 1e3 + (i >= 5 ? 1.0 : 0.0);
    u[i] = std::cos(0.9 * i * i);
    yhat[i] = 1e3 + std::sin(1.7 * i + 0.3);
  }
  const Trace tr = make(y, sp, u, yhat);
  const auto variance = [](const std::vector<double>& x) {
    if (x.empty()) return std::nan("");
    double mean = 0.0, ss = 0.0;
    for (double v : x) mean += v;
    mean /= double(x.size());
    for (double v : x) ss += (v - mean) * (v - mean);
    return ss / double(x.size());
  };
  for (int d : {0, 1, 3, 7})
    for (long from : {0L, 1L, 2L, 17L, 39L})
      for (long to : {from + 1, from + 3, from + 8, long(n)}) {
        if (to > n) continue;
        std::vector<double> e, du, pred, uu;
        double iae = 0.0, ise = 0.0;
        for (long t = from; t < to; ++t) {
          e.push_back(y[std::size_t(t)] - sp[std::size_t(t)]);
          iae += std::fabs(e.back());
          ise += e.back() * e.back();
          uu.push_back(u[std::size_t(t)]);
          if (t >= 1) du.push_back(u[std::size_t(t)] - u[std::size_t(t) - 1]);
          if (t + d < to) pred.push_back(y[std::size_t(t + d)] - yhat[std::size_t(t)]);
        }
        INFO("d = " << d << ", window [" << from << ", " << to << ")");
        const Metrics m = compute_metrics(tr, {from, to, 5, d});
        CHECK(m.at("var_e") == Approx(variance(e)).margin(1e-12));
        CHECK(m.at("iae") == Approx(iae));
        CHECK(m.at("ise") == Approx(ise));
        CHECK(m.at("var_u") == Approx(variance(uu)).margin(1e-12));
        if (du.empty()) CHECK(std::isnan(m.at("var_du")));
        else CHECK(m.at("var_du") == Approx(variance(du)).margin(1e-12));
        if (pred.empty()) {
          CHECK(std::isnan(m.at("var_pred")));
        } else {
          double mean = 0.0;
          for (double v : pred) mean += v;
          CHECK(m.at("var_pred") == Approx(variance(pred)).margin(1e-12));
          CHECK(m.at("mean_pred") == Approx(mean / double(pred.size())));
        }
      }
}

namespace {
// The reference: two passes in long double (64-bit significand, and an
// exponent range in which no sum of doubles overflows), so that it neither
// cancels nor overflows where the metrics might.
struct Reference {
  long double mean = 0, variance = 0, sum_of_squares = 0;
};
Reference reference(const std::vector<double>& x) {
  static_assert(std::numeric_limits<long double>::max_exponent > std::numeric_limits<double>::max_exponent);
  Reference r;
  for (double v : x) r.mean += v;
  r.mean /= static_cast<long double>(x.size());
  for (double v : x) {
    r.variance += (v - r.mean) * (v - r.mean);
    r.sum_of_squares += static_cast<long double>(v) * v;
  }
  r.variance /= static_cast<long double>(x.size());
  return r;
}
double relative_error(double value, long double ref) {
  return static_cast<double>(std::fabs((static_cast<long double>(value) - ref) / ref));
}
}  // namespace

TEST_CASE("windowed variances keep their digits over 10^6 samples with a persistent mean") {
  // A noise-free loop's shape: u and e settle to values far from their first
  // ones (a set-point step and a load), and the variance is the transient's
  // energy over 10^6 samples, 10^5 times smaller than the mean's square. The
  // one-pass Σx²/n − x̄² lost 7e-8 of it (issue 23 §4).
  constexpr long n = 1'000'000;
  std::vector<double> y(n), sp(n), u(n), yhat(n);
  for (long i = 0; i < n; ++i) {
    const double t = static_cast<double>(i), transient = std::exp(-t / 40.0);
    sp[std::size_t(i)] = i < 10 ? 0.0 : 1.0;
    y[std::size_t(i)] = i < 10 ? 0.0 : 1.0 - 0.4 - transient * std::cos(t / 9.0) + 1e-3 * std::sin(0.37 * t) * transient;
    u[std::size_t(i)] = 3.3 * (1.0 - transient) + 0.5 * transient * std::sin(t / 5.0);
    yhat[std::size_t(i)] = y[std::size_t(i)] + 0.2 * transient;
  }
  const Trace tr = make(y, sp, u, yhat);
  const Metrics m = compute_metrics(tr, {0, n, 50, 3});
  std::vector<double> e(n), du(n - 1), pred(n - 3);
  for (long i = 0; i < n; ++i) e[std::size_t(i)] = y[std::size_t(i)] - sp[std::size_t(i)];
  for (long i = 1; i < n; ++i) du[std::size_t(i - 1)] = u[std::size_t(i)] - u[std::size_t(i - 1)];
  for (long i = 0; i + 3 < n; ++i) pred[std::size_t(i)] = y[std::size_t(i + 3)] - yhat[std::size_t(i)];
  const Reference re = reference(e), ru = reference(u), rdu = reference(du), rp = reference(pred);
  CHECK(relative_error(m.at("var_e"), re.variance) < 1e-11);
  CHECK(relative_error(m.at("var_e_true"), re.variance) < 1e-11);
  CHECK(relative_error(m.at("ise"), re.sum_of_squares) < 1e-11);
  CHECK(relative_error(m.at("var_u"), ru.variance) < 1e-11);
  CHECK(relative_error(m.at("var_du"), rdu.variance) < 1e-11);
  CHECK(relative_error(m.at("var_pred"), rp.variance) < 1e-11);
  CHECK(relative_error(m.at("mean_pred"), rp.mean) < 1e-11);
}

TEST_CASE("metrics whose sums pass the largest double are +inf or exact, never 0 or NaN") {
  // Values a run may hold under a divergence bound as large as 1e300: a
  // geometric growth to 1e152 (its squares, not its values, overflow the
  // one-pass sums: var_e read 0), alternating signs of 1e300 (Σe² read NaN),
  // and a mean of 1e306 over many samples (Σx overflows, x̄ does not).
  std::vector<std::pair<const char*, std::vector<double>>> series;
  {
    std::vector<double> g(400);
    for (std::size_t i = 0; i < g.size(); ++i) g[i] = std::pow(10.0, 152.0 * double(i) / double(g.size() - 1));
    series.emplace_back("growth to 1e152", g);
  }
  {
    std::vector<double> alt(300);
    for (std::size_t i = 0; i < alt.size(); ++i) alt[i] = (i % 2 ? -1e300 : 1e300) * (1.0 + 1e-3 * double(i % 7));
    series.emplace_back("alternating 1e300", alt);
  }
  {
    std::vector<double> big(5000);
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = 1e306 * (1.5 + std::sin(0.1 * double(i)));
    series.emplace_back("mean 1e306", big);
  }
  for (const auto& [name, x] : series) {
    INFO(name);
    const std::size_t n = x.size();
    const std::vector<double> zero(n, 0.0);
    // x as y (so e = x), as u, and as the prediction error y(t) − ŷ(t)
    const Trace tr = make(x, zero, x, zero);
    const Metrics m = compute_metrics(tr, {0, long(n), 50, 0});
    std::vector<double> du(n - 1);
    for (std::size_t i = 1; i < n; ++i) du[i - 1] = x[i] - x[i - 1];
    const Reference r = reference(x), rdu = reference(du);
    for (const char* metric : {"var_e", "var_e_true", "ise", "iae", "offset", "var_u", "var_du", "var_pred", "mean_pred"}) {
      INFO(metric << " = " << m.at(metric));
      CHECK_FALSE(std::isnan(m.at(metric)));
    }
    const auto same = [](double value, long double ref) {
      const double want = static_cast<double>(ref);  // +inf when it is past DBL_MAX
      return std::isinf(want) ? value == want : relative_error(value, ref) < 1e-12;
    };
    CHECK(same(m.at("var_e"), r.variance));
    CHECK(same(m.at("var_u"), r.variance));
    CHECK(same(m.at("var_pred"), r.variance));
    CHECK(same(m.at("mean_pred"), r.mean));
    CHECK(same(m.at("ise"), r.sum_of_squares));
    CHECK(same(m.at("var_du"), rdu.variance));
    CHECK(m.at("var_e") > 0.0);
  }
}
