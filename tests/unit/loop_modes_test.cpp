// The loop's own modes against independent figures (issue 23, §§1-2): the
// spectral radius of an open-loop unstable plant under KFP + PI (the loop's
// poles, not the disturbance filter's), a stable loop on that plant that
// stays bounded for 10^5 samples, the Smith predictor's marginal model of
// an integrating plant classified alike over a grid of PI settings, the
// stationary variances of the outputs a random-walk load leaves stationary,
// and the expected windowed metrics of a disturbance that starts stationary.
#include "monte_carlo.hpp"
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>

using namespace delaylab;
using namespace delaylab::test;

namespace {
// The paper's first-order plant with A(q⁻¹) = 1 − 1.5 q⁻¹ (open-loop unstable),
// ξ at the output through 0.9329/A, under KFP (Rw/Rv = 0.01) + PI.
std::string unstable_plant_kfp_pi(const std::string& kp, long samples, const std::string& rest = "") {
  return "[experiment]\nname = \"t\"\nsamples = " + std::to_string(samples) +
         "\n[plant]\nplugin = \"arx\"\na = [-1.5]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n"
         "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.01\n[controller]\nplugin = \"pid\"\nkp = " +
         kp + "\nti = 14.2\n" + rest;
}

using delaylab::test::monte_carlo;
}  // namespace

TEST_CASE("an open-loop unstable plant: the spectral radius is the loop's poles' and not the disturbance filter's") {
  // independent figures: the closed-loop poles 1.125022 ± 0.028532j (kp = −1.36) and radius 0.800937 (kp = −5)
  const ExactAnalysis slow = analyze_exactly(resolve(unstable_plant_kfp_pi("-1.36", 300)), ExactDepth::exact);
  REQUIRE(slow.linear());
  CHECK(slow.spectral_radius == Approx(1.125383).margin(1e-6));
  CHECK_FALSE(slow.stable);
  bool found = false;
  for (const auto& p : slow.poles) found = found || std::abs(p - std::complex<double>(1.125022, 0.028532)) < 1e-6;
  CHECK(found);
  const ExactAnalysis fast = analyze_exactly(resolve(unstable_plant_kfp_pi("-5", 300)), ExactDepth::exact);
  CHECK(fast.spectral_radius == Approx(0.800937).margin(1e-6));
  CHECK(fast.stable);
  CHECK(std::isfinite(fast.offset_load));
}

TEST_CASE("a stable loop on an open-loop unstable plant stays bounded over 10^5 samples where the analysis says") {
  const Experiment e = resolve(unstable_plant_kfp_pi(
      "-5", 100000, "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n"));
  const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
  REQUIRE(x.stable);
  const RunResult r = run(e);
  INFO(r.status.message);
  REQUIRE(r.status.ok());
  const auto& y = r.trace.column("y");
  REQUIRE(y.size() == 100000u);
  // the single difference equation y(t) = 1.5 y(t−1) − 0.1717 u(t−4) + 0.9329 ξ(t) settles at 4.41261
  const double settled = 1.0 - (x.offset_setpoint + 0.4 * x.offset_load);
  CHECK(y.back() == Approx(settled).margin(1e-9));
  CHECK(y.back() == Approx(4.41261).margin(1e-5));
  double largest = 0.0;
  for (double v : y) largest = std::max(largest, std::fabs(v));
  CHECK(largest < 100.0);
}

TEST_CASE("the Smith predictor's model of an integrating plant: a marginal mode classified alike in every cell") {
  // ipdt K = 0.1, θ = 4 s, Ts = 1 s: the SP cannot reject an input load on an
  // integrating plant; y settles at 1.2 after a 0.5 load with y* = 1, an
  // offset of −K θ = −0.4 per unit load, in each of the 16 PI settings
  for (const double kp : {0.3, 0.3 + (2.0 - 0.3) / 3, 0.3 + 2 * (2.0 - 0.3) / 3, 2.0})
    for (const double ti : {10.0, 10.0 + 70.0 / 3, 10.0 + 140.0 / 3, 80.0}) {
      INFO("kp = " << kp << ", ti = " << ti);
      const Experiment e = resolve(
          "[experiment]\nname = \"t\"\nsamples = 3000\n[plant]\nplugin = \"ipdt\"\ngain = 0.1\ntheta = 4.0\nts = 1.0\n"
          "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = " +
          std::to_string(kp) + "\nti = " + std::to_string(ti) +
          "\n[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n[[disturbance]]\nplugin = \"step\"\nat = 500\nsize = 0.5\n");
      const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
      REQUIRE(x.linear());
      CHECK_FALSE(x.stable);  // the model's integrator is on the unit circle, in every cell
      CHECK(x.outputs_bounded);
      CHECK(x.offset_load == Approx(-0.4).margin(1e-9));
      const RunResult r = run(e);
      REQUIRE(r.status.ok());
      CHECK(r.trace.column("y").back() == Approx(1.2).margin(1e-6));
    }
}

TEST_CASE("a random-walk load: every output the loop keeps stationary has its variance") {
  // the paper's noise-free first-order plant under SP + PI with a random-walk load of 1e-3 per sample;
  // independent figures var(e) = 0.260858, var(Δu) = 0.0041911, var(pred) = 0.056163 (Monte Carlo over
  // 4 × 395 000 samples: 0.2624, 0.004194, 0.05643)
  const Experiment e = resolve(std::string("[experiment]\nname = \"t\"\nsamples = 300\n") + first_order_plant +
                               "[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller + setpoint_step +
                               "[[disturbance]]\nplugin = \"random_walk\"\nvariance = 0.001\n");
  const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
  REQUIRE(x.stable);
  CHECK(x.variance[ClosedLoop::e] == Approx(0.260858).epsilon(1e-5));
  CHECK(x.variance[ClosedLoop::du] == Approx(0.0041911).epsilon(1e-4));
  CHECK(x.variance[ClosedLoop::pred] == Approx(0.056163).epsilon(1e-5));
  CHECK(std::isfinite(x.variance[ClosedLoop::e_true]));
  // u follows the walk: it has no stationary variance, and the analysis says why
  CHECK(std::isnan(x.variance[ClosedLoop::u]));
  CHECK(x.not_stationary.find("u") != std::string::npos);
  CHECK(x.not_stationary.find("random_walk") != std::string::npos);
}

TEST_CASE("a disturbance that starts stationary: the expected windowed metrics follow its start") {
  // a slow AR(1) load of unit variance on the paper's PI loop, measured from t = 0 over a short window:
  // a start from rest and a stationary start differ by far more than the Monte Carlo error
  for (const char* start : {"stationary", "rest"}) {
    INFO("start = " << start);
    const Experiment e = resolve(std::string("[experiment]\nname = \"t\"\nsamples = 60\nseed = 3\n") + first_order_plant +
                                 "[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller +
                                 "[[disturbance]]\nplugin = \"ar1\"\nphi = 0.98\nvariance = 1.0\nstart = \"" + start +
                                 "\"\n[metrics]\nstart = 0\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
    REQUIRE(x.expected);
    const auto mc = monte_carlo(e, 4000);
    for (const char* metric : {"var_e", "iae", "ise", "var_u", "var_du", "var_pred"}) {
      const Aggregate& a = mc.at(metric);
      const double v = x.expected->at(metric);
      INFO(metric << ": expected " << v << ", Monte Carlo " << a.mean << " ± " << a.ci95);
      CHECK(std::fabs(a.mean - v) <= 2.5 * a.ci95);
    }
  }
}
