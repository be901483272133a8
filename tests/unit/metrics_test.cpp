// Metrics against hand-computed values on known traces.
#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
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
