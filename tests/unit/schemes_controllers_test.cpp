// The controllers of issue 26 (minimum_variance, lqg, gpc) against
// independent computations: the k-step prediction-error variance (the
// impulse response of C/A, summed), the paper's own laws (Eqs. 31, 32) run
// by their own plugins, every other built-in controller's exact cost, long
// Monte Carlo runs, and each realization against its own run.
#include "monte_carlo.hpp"
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

double variance(const ExactAnalysis& x, ClosedLoop::Output out) { return x.variance[static_cast<std::size_t>(out)]; }

// var of Σ_{i<k} f_i ε(t−i) for the first k terms of the impulse response of
// C/A, by running the recursion A f = C on a unit impulse.
double prediction_error_variance(const std::vector<double>& a, const std::vector<double>& c, int k, double sigma2) {
  std::vector<double> f;
  for (int i = 0; i < k; ++i) {
    double v = i == 0 ? 1.0 : (i - 1 < static_cast<int>(c.size()) ? c[static_cast<std::size_t>(i - 1)] : 0.0);
    for (std::size_t j = 1; j <= a.size() && j <= static_cast<std::size_t>(i); ++j)
      v -= a[j - 1] * f[static_cast<std::size_t>(i) - j];
    f.push_back(v);
  }
  double s = 0.0;
  for (double v : f) s += v * v;
  return sigma2 * s;
}

// Largest |a − b| / max(1, |b|) over a run.
double worst(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double w = 0.0;
  for (std::size_t t = 0; t < a.size(); ++t) w = std::max(w, std::fabs(a[t] - b[t]) / std::max(1.0, std::fabs(b[t])));
  return w;
}

using delaylab::test::monte_carlo;

const std::string header = "[experiment]\nname = \"t\"\nsamples = 400\n";

}  // namespace

TEST_CASE("minimum_variance: the exact var(y) is the (d+1)-step prediction-error variance c²σ² Σ a^{2i}, the minimum") {
  const double sigma2 = 0.01, c = 0.9329, a = 0.9321;
  for (int d : {0, 3, 7}) {
    const std::string plant = "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = " + std::to_string(d) +
                              "\ndisturbance_gain = 0.9329\n";
    const Experiment e = resolve(header + plant + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"minimum_variance\"\n"
                                 "[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    REQUIRE(x.linear());
    REQUIRE(x.stable);
    double expected = 0.0;
    for (int i = 0; i <= d; ++i) expected += std::pow(a, 2 * i);
    expected *= c * c * sigma2;
    INFO("d = " << d << ": exact var(e) " << variance(x, ClosedLoop::e) << ", c²σ² Σ a^{2i} = " << expected);
    CHECK(std::fabs(variance(x, ClosedLoop::e) - expected) <= 1e-9 * expected);
    CHECK(std::fabs(variance(x, ClosedLoop::y) - expected) <= 1e-9 * expected);
  }
}

TEST_CASE("minimum_variance: the second-order plant and a noise polynomial C reach their own k-step minimum") {
  // ξ = (1 + 0.5 q⁻¹) ε through an MA(1) disturbance: the ARMAX noise C = 1 + 0.5 q⁻¹
  const std::string plant = std::string(second_order_plant);
  const std::string ma = "[[disturbance]]\nplugin = \"arma\"\na = [0.0]\nc = [0.5]\nnoise_variance = 0.02\n";
  const std::vector<double> a{-1.8954, 0.8981};
  const double with_c = prediction_error_variance(a, {0.5}, 4, 0.02);
  const Experiment matched = resolve(header + plant + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"minimum_variance\"\nc = [0.5]\n" + ma);
  const ExactAnalysis x = analyze_exactly(matched, ExactDepth::exact);
  REQUIRE(x.stable);
  CHECK(std::fabs(variance(x, ClosedLoop::e) - with_c) <= 1e-9 * with_c);
  // the law for C = 1 on the same noise does worse
  const Experiment unmatched = resolve(header + plant + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"minimum_variance\"\n" + ma);
  const ExactAnalysis y = analyze_exactly(unmatched, ExactDepth::exact);
  REQUIRE(y.stable);
  CHECK(variance(y, ClosedLoop::e) > with_c * (1.0 + 1e-6));
}

TEST_CASE("minimum_variance: noise-free set-point tracking is Eq. 31's (the predictive law), sample for sample") {
  for (const char* plant : {first_order_plant, second_order_plant}) {
    for (const char* lookahead : {"false", "true"}) {
      const std::string sp = "[setpoint]\ninitial = 0.5\nsteps = [{ at = 10, value = 1.0 }, { at = 200, value = -1.0 }]\n";
      const std::string la = std::string("lookahead = ") + lookahead + "\n";
      const RunResult mv = run(resolve(header + plant + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"minimum_variance\"\n" + la + sp));
      const RunResult eq31 = run(resolve(header + plant + "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"predictive\"\n" + la + sp));
      REQUIRE(mv.status.ok());
      REQUIRE(eq31.status.ok());
      INFO(plant << "look-ahead " << lookahead);
      CHECK(worst(mv.trace.column("y"), eq31.trace.column("y")) < 1e-9);
      CHECK(worst(mv.trace.column("u"), eq31.trace.column("u")) < 1e-9);
    }
  }
}

TEST_CASE("gpc: n1 = n2 = d+1, nu = 1, lambda = 0 is incremental_predictive (Eq. 32), sample for sample, with noise") {
  const std::string noise = "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.1\n";
  const std::string rest = "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n[[disturbance]]\nplugin = \"step\"\nat = 150\nsize = 0.5\n";
  for (const char* plant : {first_order_plant, second_order_plant}) {
    for (const char* predictor : {"plugin = \"mkfp\"\nrw_over_rv = 0.1\n", "plugin = \"smith\"\nalpha = 0.5\n"}) {
      const std::string base = header + plant + noise + "[predictor]\n" + predictor;
      const RunResult gpc = run(resolve(base + "[controller]\nplugin = \"gpc\"\nn1 = 4\nn2 = 4\nnu = 1\nlambda = 0\n" + rest), 3);
      const RunResult gpc_default = run(resolve(base + "[controller]\nplugin = \"gpc\"\n" + rest), 3);
      const RunResult eq32 = run(resolve(base + "[controller]\nplugin = \"incremental_predictive\"\n" + rest), 3);
      REQUIRE(gpc.status.ok());
      REQUIRE(eq32.status.ok());
      INFO(plant << predictor);
      CHECK(worst(gpc.trace.column("u"), eq32.trace.column("u")) < 1e-9);
      CHECK(worst(gpc.trace.column("y"), eq32.trace.column("y")) < 1e-9);
      CHECK(worst(gpc_default.trace.column("u"), eq32.trace.column("u")) < 1e-9);
    }
  }
}

TEST_CASE("gpc: a larger lambda gives a smaller exact var(du) always, and a larger var(e) once lambda leaves the deadbeat end") {
  // stationary noise, noisy predictions: var(Δu) falls with λ; var(e) falls too here, since the
  // deadbeat law (λ = 0) passes the prediction noise on (not a trade-off: checked for Δu only)
  const std::string noise = "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.1\n";
  for (const char* horizons : {"n1 = 4\nn2 = 4\nnu = 1\n", "n1 = 4\nn2 = 12\nnu = 3\n", "n2 = 20\nnu = 1\nt = [-0.8]\n"}) {
    double last_du = std::numeric_limits<double>::infinity();
    for (double lambda : {0.0, 0.001, 0.01, 0.1, 1.0, 10.0}) {
      const Experiment e = resolve(header + first_order_plant + noise +
                                   "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.1\n[controller]\nplugin = \"gpc\"\n" +
                                   horizons + "lambda = " + std::to_string(lambda) + "\n");
      const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
      REQUIRE(x.stable);
      const double du = variance(x, ClosedLoop::du);
      INFO(horizons << "λ = " << lambda << ": var(Δu) " << du << ", var(e) " << variance(x, ClosedLoop::e));
      CHECK(du < last_du);
      last_du = du;
    }
  }
  // the CARIMA disturbance GPC is designed for (a random walk at the output, no measurement noise):
  // from λ = 0.01 on, the classic trade-off, var(e) up and var(Δu) down (expected values over the window)
  double last_du = std::numeric_limits<double>::infinity(), last_e = 0.0;
  for (double lambda : {0.01, 0.03, 0.1, 0.3, 1.0, 3.0}) {
    const Experiment e = resolve(std::string("[experiment]\nname = \"t\"\nsamples = 2000\n") + first_order_plant +
                                 "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 10000\n[controller]\nplugin = \"gpc\"\nlambda = " +
                                 std::to_string(lambda) + "\n[[disturbance]]\nplugin = \"random_walk\"\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
    REQUIRE(x.expected);
    const double du = x.expected->at("var_du"), err = x.expected->at("var_e");
    INFO("random walk, λ = " << lambda << ": var(Δu) " << du << ", var(e) " << err);
    CHECK(du < last_du);
    CHECK(err > last_e);
    last_du = du, last_e = err;
  }
}

TEST_CASE("gpc: the T filter changes the load response but not the set-point response of a perfect model") {
  const std::string sp = "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n";
  const std::string load = "[[disturbance]]\nplugin = \"step\"\nat = 150\nsize = 0.5\n";
  const std::string base = header + second_order_plant + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.1\n"
                           "[controller]\nplugin = \"gpc\"\nn2 = 10\nnu = 2\nlambda = 0.1\n";
  const RunResult plain = run(resolve(base + sp)), filtered = run(resolve(base + "t = [-0.7]\n" + sp));
  CHECK(worst(filtered.trace.column("y"), plain.trace.column("y")) < 1e-9);
  const RunResult plain_load = run(resolve(base + sp + load)), filtered_load = run(resolve(base + "t = [-0.7]\n" + sp + load));
  CHECK(worst(filtered_load.trace.column("y"), plain_load.trace.column("y")) > 1e-3);
  // and both remove the load (integral action, mkfp): the exact load offset is 0
  for (const char* t : {"", "t = [-0.7]\n"}) {
    const ExactAnalysis x = analyze_exactly(resolve(base + t + sp + load), ExactDepth::exact);
    REQUIRE(x.stable);
    CHECK(std::fabs(x.offset_load) < 1e-9);
  }
}

namespace {
// J = var(e) + ρ var(u), exact; infinity for a loop without a stationary variance.
double cost(const std::string& toml, double rho) {
  const ExactAnalysis x = analyze_exactly(resolve(toml), ExactDepth::exact);
  REQUIRE(x.linear());
  if (!x.stable) return std::numeric_limits<double>::infinity();
  return variance(x, ClosedLoop::e) + rho * variance(x, ClosedLoop::u);
}
}  // namespace

TEST_CASE("lqg: its exact J = var(y) + rho var(u) is the lowest of every built-in controller's, and Monte Carlo agrees") {
  struct Case {
    const char* plant;
    const char* noise;
    const char* rw_over_rv;
    std::vector<double> kps;
  };
  const std::vector<Case> cases = {
      {first_order_plant, "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.1\n", "0.1",
       {-0.2, -0.5, -1.0, -1.36, -2.0, -3.0}},
      {second_order_plant, "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.01\n", "1.0",
       {0.05, 0.1, 0.2, 0.4, 0.6}},
  };
  for (const Case& c : cases) {
    for (double rho : {0.01, 0.1}) {
      const std::string base = header + c.plant + c.noise;
      const std::string kfp = std::string("[predictor]\nplugin = \"kfp\"\nrw_over_rv = ") + c.rw_over_rv + "\n";
      const std::string mkfp = std::string("[predictor]\nplugin = \"mkfp\"\nrw_over_rv = ") + c.rw_over_rv + "\n";
      const std::string lqg = base + kfp + "[controller]\nplugin = \"lqg\"\nrho = " + std::to_string(rho) + "\n";
      const double j_lqg = cost(lqg, rho);
      INFO(c.plant << "ρ = " << rho << ": J(lqg) = " << j_lqg);
      REQUIRE(std::isfinite(j_lqg));
      std::vector<std::pair<std::string, std::string>> others = {
          {"kfp + Eq. 31", base + kfp + "[controller]\nplugin = \"predictive\"\n"},
          {"mkfp + Eq. 32", base + mkfp + "[controller]\nplugin = \"incremental_predictive\"\n"},
          {"minimum variance", base + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"minimum_variance\"\n"},
          {"kfp + lqg, rho_du", base + kfp + "[controller]\nplugin = \"lqg\"\nrho = " + std::to_string(rho) + "\nrho_du = 0.05\n"},
          {"mkfp + lqg, incremental", base + mkfp + "[controller]\nplugin = \"lqg\"\nrho = 0\nrho_du = 0.05\n"},
      };
      for (double lambda : {0.0, 0.01, 0.1, 1.0})
        for (const char* h : {"n2 = 4\n", "n2 = 10\nnu = 2\n"})
          others.push_back({"gpc λ = " + std::to_string(lambda),
                            base + mkfp + "[controller]\nplugin = \"gpc\"\n" + h + "lambda = " + std::to_string(lambda) + "\n"});
      for (double kp : c.kps)
        for (double ti : {0.0, 5.0, 14.2, 30.0, 60.0})
          for (const std::string& pred : {kfp, mkfp, std::string("[predictor]\nplugin = \"smith\"\n")})
            others.push_back({"PI Kp = " + std::to_string(kp) + ", Ti = " + std::to_string(ti),
                              base + pred + "[controller]\nplugin = \"pid\"\nkp = " + std::to_string(kp) +
                                  "\nti = " + std::to_string(ti) + "\n"});
      int finite = 0;
      for (const auto& [name, toml] : others) {
        const double j = cost(toml, rho);
        finite += std::isfinite(j);
        INFO(name << ": J = " << j);
        CHECK(j_lqg <= j * (1.0 + 1e-9));
      }
      CHECK(finite > 20);
    }
  }
  // Monte Carlo: 32 runs of 2 × 10^4 samples agree with the exact var(e) and var(u)
  const Experiment e = resolve(std::string("[experiment]\nname = \"t\"\nsamples = 20000\nseed = 9\n") + first_order_plant +
                               "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.1\n"
                               "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.1\n[controller]\nplugin = \"lqg\"\nrho = 0.1\n"
                               "[metrics]\nstart = 500\n");
  // the Monte Carlo means estimate the expected windowed metrics (exact.hpp), which the stationary
  // variances approach as the window grows
  const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
  REQUIRE(x.expected);
  const auto mc = monte_carlo(e, 32);
  for (const char* metric : {"var_e", "var_u"}) {
    const Aggregate& a = mc.at(metric);
    const double expected = x.expected->at(metric);
    INFO(metric << ": expected " << expected << ", Monte Carlo " << a.mean << " ± " << a.ci95);
    CHECK(std::fabs(a.mean - expected) <= 1.7 * a.ci95);
  }
}

TEST_CASE("lqg: its gain is the (n+d)-state LQ gain, by plain Riccati iteration on Eqs. 6-7, and the delay states get none") {
  // the first-order plant: u = u_ss y* − k ŷ(t+d|t), so the realization's D holds −k
  for (double rho : {0.01, 0.1, 1.0}) {
    const Experiment e = resolve(header + first_order_plant + "[predictor]\nplugin = \"kfp\"\n[controller]\nplugin = \"lqg\"\nrho = " +
                                 std::to_string(rho) + "\n");
    REQUIRE(e.controller.linearity);
    const LinearRealization& r = e.controller.linearity->realization();
    const int d = e.design_model.delay;
    const double k = -r.D(0, 2 * d + 2);
    const StateSpace ss = augmented_state_space(e.design_model);
    // P ← ΘᵀΘ + Φᵀ P Φ − Φᵀ P Λ (ρ + Λᵀ P Λ)⁻¹ Λᵀ P Φ from P = 0, to its fixed point
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(ss.size(), ss.size());
    const Eigen::MatrixXd Q = ss.theta.transpose() * ss.theta;
    for (int i = 0; i < 200000; ++i) {
      const Eigen::VectorXd pl = P * ss.lambda;
      const Eigen::MatrixXd next = Q + ss.phi.transpose() * P * ss.phi -
                                   (ss.phi.transpose() * pl) * (pl.transpose() * ss.phi) / (rho + ss.lambda.dot(pl));
      const double change = (next - P).norm();
      P = next;
      if (change < 1e-15 * P.norm()) break;
    }
    const Eigen::RowVectorXd K = (ss.lambda.transpose() * P * ss.phi) / (rho + ss.lambda.dot(P * ss.lambda));
    INFO("ρ = " << rho << ": lqg k = " << k << ", (n+d)-state K = " << K);
    CHECK(std::fabs(K(0) - k) <= 1e-8 * std::fabs(k));
    CHECK(K.tail(d).norm() <= 1e-10 * std::fabs(k));
  }
}

TEST_CASE("lqg: the incremental form (rho = 0, rho_du > 0) removes a load with the mkfp, and the positional form keeps an offset") {
  const std::string base = header + first_order_plant + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.1\n";
  const ExactAnalysis incremental = analyze_exactly(resolve(base + "[controller]\nplugin = \"lqg\"\nrho = 0\nrho_du = 0.1\n"), ExactDepth::exact);
  REQUIRE(incremental.stable);
  CHECK(std::fabs(incremental.offset_load) < 1e-9);
  CHECK(std::fabs(incremental.offset_setpoint) < 1e-9);
  const ExactAnalysis positional = analyze_exactly(resolve(base + "[controller]\nplugin = \"lqg\"\nrho = 0.1\n"), ExactDepth::exact);
  REQUIRE(positional.stable);
  CHECK(std::fabs(positional.offset_setpoint) < 1e-9);  // the steady-state target
  CHECK(std::fabs(positional.offset_load) > 1e-3);
}

TEST_CASE("the new controllers' realizations reproduce their own runs, and with limits they are not linear but run") {
  const std::string rest = "[setpoint]\ninitial = 0.5\nsteps = [{ at = 10, value = 1.0 }, { at = 200, value = -1.0 }]\n"
                           "[[disturbance]]\nplugin = \"sine\"\nat = 120\namplitude = 0.2\nperiod = 17\nphase = 0.3\n"
                           "[[disturbance]]\nplugin = \"step\"\nat = 250\nsize = -0.3\n";
  // the third-order model with d = 0 exercises lqg's reconstruction from past filtered outputs (n > d + 1)
  const std::string third = "[plant]\nplugin = \"arx\"\na = [-1.5, 0.7, -0.1]\nb = [0.5, 0.2, 0.1]\ndelay = 0\n";
  const std::vector<std::string> plants = {first_order_plant, second_order_plant, third};
  const std::vector<std::string> controllers = {
      "plugin = \"minimum_variance\"\n",
      "plugin = \"minimum_variance\"\nc = [0.3, 0.1]\nlookahead = true\n",
      "plugin = \"lqg\"\nrho = 0.1\n",
      "plugin = \"lqg\"\nrho = 0.1\nrho_du = 0.5\nlookahead = true\n",
      "plugin = \"lqg\"\nrho = 0\nrho_du = 0.5\n",
      "plugin = \"gpc\"\nn2 = 8\nnu = 2\nlambda = 0.1\n",
      "plugin = \"gpc\"\nn1 = 2\nn2 = 8\nnu = 3\nlambda = 0.5\nt = [-0.8, 0.1]\nlookahead = true\n",
  };
  for (const auto& plant : plants) {
    for (const auto& controller : controllers) {
      const std::string toml = header + plant + "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 1.0\n[controller]\n" + controller + rest;
      INFO(toml);
      const Experiment e = resolve(toml);
      const Composition comp = compose_closed_loop(e);
      REQUIRE(comp.not_linear.empty());
      const RunResult r = run(e);
      REQUIRE(r.status.ok());
      const Eigen::MatrixXd z = deterministic_response(*comp.loop, e);
      for (const auto& [signal, out] : std::vector<std::pair<std::string, int>>{{"y", ClosedLoop::y}, {"u", ClosedLoop::u}}) {
        const std::vector<double> v = r.trace.column(signal);
        double w = 0.0;
        for (std::size_t t = 0; t < v.size(); ++t)
          w = std::max(w, std::fabs(v[t] - z(Eigen::Index(t), out)) / std::max(1.0, std::fabs(z(Eigen::Index(t), out))));
        CHECK(w < 1e-9);
      }
      // limited: not linear, says why, runs, and stays within the limits
      const Experiment limited = resolve(toml, {"controller.u_min=-2.0", "controller.u_max=2.0"});
      const Composition none = compose_closed_loop(limited);
      CHECK_FALSE(none.loop);
      REQUIRE(none.not_linear.size() == 1);
      CHECK(none.not_linear[0].find("limited") != std::string::npos);
      const RunResult lr = run(limited);
      REQUIRE(lr.status.ok());
      for (double u : lr.trace.column("u")) CHECK((u >= -2.0 && u <= 2.0));
    }
  }
}

TEST_CASE("the new controllers refuse bad parameters, naming them") {
  struct Bad {
    std::string controller, parameter;
  };
  const std::vector<Bad> bad = {
      {"plugin = \"gpc\"\nn2 = 3\n", "n2"},
      {"plugin = \"gpc\"\nn1 = 9\nn2 = 8\n", "n1"},
      {"plugin = \"gpc\"\nn2 = 5\nnu = 3\n", "nu"},
      {"plugin = \"gpc\"\nt = [-1.5]\n", "t"},
      {"plugin = \"minimum_variance\"\nc = [2.0]\n", "c"},
      {"plugin = \"lqg\"\nrho = 0\n", "rho"},
      {"plugin = \"lqg\"\nu_min = 1\nu_max = 0\n", "u_max"},
  };
  for (const auto& b : bad) {
    INFO(b.controller);
    try {
      resolve(header + first_order_plant + "[predictor]\nplugin = \"kfp\"\n[controller]\n" + b.controller);
      FAIL("accepted");
    } catch (const std::exception& e) {
      CHECK(std::string(e.what()).find(b.parameter) != std::string::npos);
    }
  }
}
