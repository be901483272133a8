// Metrics against hand-computed values on known traces.
#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <cmath>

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
