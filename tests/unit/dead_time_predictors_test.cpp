// The imc and filtered_smith predictors (plugins/predictors/imc,
// plugins/predictors/filtered_smith; <delaylab/predictor_filters.hpp>)
// against the Smith predictor they generalise, against the plant they
// predict, and against their own linear realizations and analysis.
#include "test_support.hpp"

#include "analysis.hpp"
#include "exact.hpp"
#include "metrics.hpp"

#include <delaylab/predictor_filters.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

using namespace delaylab;
using namespace delaylab::test;

namespace {
const std::string noisy_first = std::string(first_order_plant) +
                                "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";
const std::string noisy_second = std::string(second_order_plant) +
                                 "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n";
const std::string load_step = "[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n";
const std::string second_pi = "plugin = \"pid\"\nkp = 0.05\nti = 20.0\n";

// The level loop of experiments/examples/level-loop-load.toml: K e^(−θs)/s,
// K = 0.02, θ = 10 s, Ts = 1 s, a load at the input; PI Kp = 5, Ti = 40 s.
const std::string level_plant = "[plant]\nplugin = \"ipdt\"\ngain = 0.02\ntheta = 10.0\nts = 1.0\n";
const std::string level_pi = "plugin = \"pid\"\nkp = 5.0\nti = 40.0\n";
const std::string level_load = "[[disturbance]]\nplugin = \"step\"\nat = 50\nsize = -0.2\n";

// An unstable first-order process K e^(−θs)/(τs + 1), τ = −10 s (pole at
// e^(0.1) per sample), θ = 3 s, and a PI that stabilises it without delay.
const std::string unstable_plant = "[plant]\nplugin = \"fopdt\"\ngain = 1.0\ntau = -10.0\ntheta = 3.0\nts = 1.0\n";
const std::string unstable_pi = "plugin = \"pid\"\nkp = -3.0\nti = 15.0\n";

std::unique_ptr<Instance<Predictor>> make_predictor(const Experiment& e) {
  static const RandomStream rng(1);
  return std::make_unique<Instance<Predictor>>(
      PluginRegistry::create<Predictor>(*e.predictor.entry, BuildContext{e.predictor.params, &e.design_model, rng, 1000}));
}

// The predictor's realization, simulated beside the predictor itself on
// random y and u: the largest difference over every output.
double realization_error(const Experiment& e, int samples = 600) {
  auto p = make_predictor(e);
  const Linearity lin = (*p)->linearity();
  REQUIRE(lin.is_linear());
  const LinearRealization& r = lin.realization();
  REQUIRE(check_realization(r, PluginKind::predictor, e.design_model.delay, (*p)->extra_signals()).empty());
  std::mt19937_64 gen(11);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(r.states());
  double worst = 0.0;
  for (int t = 0; t < samples; ++t) {
    const Eigen::Vector2d s(normal(gen), normal(gen));
    const Prediction& pr = (*p)->update(s(0));
    const Eigen::VectorXd z = r.C * x + r.D * s;
    const int d = e.design_model.delay;
    for (int i = 0; i <= d; ++i) worst = std::max(worst, std::fabs(pr.yhat[std::size_t(i)] - z(i)) / std::max(1.0, std::fabs(z(i))));
    for (std::size_t k = 0; k < pr.extra.size(); ++k)
      worst = std::max(worst, std::fabs(pr.extra[k] - z(d + 1 + Eigen::Index(k))));
    (*p)->advance(s(1));
    x = (r.A * x + r.B * s).eval();
  }
  return worst;
}

// ŷ(t+d|t) of the predictor for a unit impulse of y at t = 0 and u = 0.
std::vector<double> y_impulse_response(const Experiment& e, int samples) {
  auto p = make_predictor(e);
  std::vector<double> h;
  for (int t = 0; t < samples; ++t) {
    h.push_back((*p)->update(t == 0 ? 1.0 : 0.0).delay_compensated());
    (*p)->advance(0.0);
  }
  return h;
}

double largest_abs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}
}  // namespace

TEST_CASE("imc with lambda = 0 is smith with alpha = 1, bit for bit, over a noisy run") {
  for (const std::string* plant : {&noisy_first, &noisy_second}) {
    const std::string& pi = plant == &noisy_first ? pi_controller : second_pi;
    for (const char* imc : {"plugin = \"imc\"\n", "plugin = \"imc\"\nlambda = 0.0\norder = 3\n"}) {
      const RunResult a = run(resolve(experiment(*plant, imc, pi, setpoint_step + load_step, 2000)));
      const RunResult b = run(resolve(experiment(*plant, "plugin = \"smith\"\nalpha = 1.0\n", pi, setpoint_step + load_step, 2000)));
      REQUIRE(a.status.ok());
      REQUIRE(b.status.ok());
      for (const char* signal : {"y", "u", "yhat", "y_f"}) {
        INFO(signal << ", " << imc);
        CHECK(a.trace.column(signal) == b.trace.column(signal));
      }
    }
  }
}

TEST_CASE("imc of order 1 is smith with alpha = 1 - lambda, and given polynomials are the designed filter") {
  for (double lambda : {0.3, 0.8}) {
    const std::string alpha = "plugin = \"smith\"\nalpha = " + std::to_string(1.0 - lambda) + "\n";
    const RunResult s = run(resolve(experiment(noisy_first, alpha, pi_controller, setpoint_step + load_step, 2000)));
    const RunResult i = run(resolve(experiment(noisy_first, "plugin = \"imc\"\nlambda = " + std::to_string(lambda) + "\n",
                                               pi_controller, setpoint_step + load_step, 2000)));
    const auto& us = s.trace.column("u");
    const auto& ui = i.trace.column("u");
    for (std::size_t t = 0; t < us.size(); ++t) REQUIRE(ui[t] == Approx(us[t]).margin(1e-12));
    // order 2 designed, and the same filter given as (1 − λ)² / (1 − 2λq⁻¹ + λ²q⁻²)
    const std::string l = std::to_string(lambda);
    const RunResult designed = run(resolve(experiment(noisy_first, "plugin = \"imc\"\nlambda = " + l + "\norder = 2\n",
                                                      pi_controller, setpoint_step + load_step, 2000)));
    const RunResult given = run(resolve(experiment(
        noisy_first,
        "plugin = \"imc\"\nfilter_num = [" + std::to_string((1 - lambda) * (1 - lambda)) + "]\nfilter_den = [1.0, " +
            std::to_string(-2 * lambda) + ", " + std::to_string(lambda * lambda) + "]\n",
        pi_controller, setpoint_step + load_step, 2000)));
    const auto& yd = designed.trace.column("yhat");
    const auto& yg = given.trace.column("yhat");
    for (std::size_t t = 0; t < yd.size(); ++t) REQUIRE(yg[t] == Approx(yd[t]).margin(1e-9));
    CHECK(designed.trace.column("yhat") != s.trace.column("yhat"));  // order 2 is another filter
  }
}

TEST_CASE("imc's G_F appears in the analysis, and is what the predictor applies to y") {
  for (const char* pred : {"plugin = \"imc\"\nlambda = 0.6\norder = 3\n",
                           "plugin = \"imc\"\nfilter_num = [0.2, 0.1]\nfilter_den = [1.0, -0.7]\n"}) {
    INFO(pred);
    const Experiment e = resolve(experiment(first_order_plant, pred, pi_controller));
    const nlohmann::json a = analyze_predictor(e);
    CHECK(a["predictor"] == "imc");
    FilterTransferFunction gf;
    gf.num = a["gf"]["num"].get<std::vector<double>>();
    gf.den = a["gf"]["den"].get<std::vector<double>>();
    // ŷ(t+d|t) = G_p u + G_F (y − G_m u): with u = 0, its response to y is G_F's
    const std::vector<double> h = gf.impulse_response(60);
    const std::vector<double> run = y_impulse_response(e, 60);
    for (std::size_t t = 0; t < h.size(); ++t) REQUIRE(run[t] == Approx(h[t]).margin(1e-12));
  }
  // the designed filter in closed form: (1 − λ)^r / (1 − λq⁻¹)^r, r-fold pole at λ
  const Experiment e = resolve(experiment(first_order_plant, "plugin = \"imc\"\nlambda = 0.5\norder = 2\n", pi_controller));
  const nlohmann::json a = analyze_predictor(e);
  CHECK(a["gf"]["num"].get<std::vector<double>>() == std::vector<double>{0.25});
  CHECK(a["gf"]["den"].get<std::vector<double>>() == std::vector<double>{1.0, -1.0, 0.25});
  CHECK(a["gf"]["dc_gain"].get<double>() == Approx(1.0).margin(1e-15));
  CHECK(a["filter_poles"].size() == 2);
}

TEST_CASE("imc and filtered_smith refuse unusable parameters, naming them") {
  struct Case {
    std::string predictor, param, words;
  };
  const std::vector<Case> cases = {
      {"plugin = \"imc\"\nlambda = 1.0\n", "lambda", "[0, 1)"},
      {"plugin = \"imc\"\nfilter_num = [1.0]\nfilter_den = [1.0, -1.5]\n", "filter_den", "unit circle"},
      {"plugin = \"imc\"\nfilter_num = [1.0]\nfilter_den = [0.0, 1.0]\n", "filter_den", "must not be 0"},
      {"plugin = \"imc\"\nfilter_num = [1.0]\n", "filter_den", "both filter_num and filter_den"},
      {"plugin = \"imc\"\nlambda = 0.5\nfilter_num = [0.5]\nfilter_den = [1.0, -0.5]\n", "lambda", "one or the other"},
      {"plugin = \"filtered_smith\"\nlambda = 1.0\n", "lambda", "[0, 1)"},
  };
  for (const auto& c : cases) {
    INFO(c.predictor);
    try {
      resolve(experiment(first_order_plant, c.predictor, pi_controller));
      FAIL("expected a ConfigError");
    } catch (const ConfigError& e) {
      CHECK_THAT(e.what(), Catch::Contains("predictor." + c.param) && Catch::Contains(c.words));
    }
  }
}

TEST_CASE("filtered_smith on a stable model is smith with alpha = 1 - lambda") {
  for (double lambda : {0.0, 0.4}) {
    const std::string fs = "plugin = \"filtered_smith\"\nlambda = " + std::to_string(lambda) + "\n";
    const std::string sp = "plugin = \"smith\"\nalpha = " + std::to_string(1.0 - lambda) + "\n";
    const RunResult a = run(resolve(experiment(noisy_first, fs, pi_controller, setpoint_step + load_step, 3000)));
    const RunResult b = run(resolve(experiment(noisy_first, sp, pi_controller, setpoint_step + load_step, 3000)));
    REQUIRE(a.status.ok());
    const auto& ya = a.trace.column("yhat");
    const auto& yb = b.trace.column("yhat");
    for (std::size_t t = 0; t < ya.size(); ++t) REQUIRE(ya[t] == Approx(yb[t]).margin(1e-9));
  }
}

TEST_CASE("filtered_smith predicts y(t+i) exactly for i = 0 … d on a perfect, noise-free model") {
  // open loop on the design model itself, with a rich input: stable, integrating (with a lag), unstable
  const std::vector<ArxModel> models = {
      ArxModel{{-1.8954, 0.8981}, {0.7975, -0.7758}, 3, 1.0, 0.0},
      ArxModel{{-1.6065, 0.6065}, {0.2, 0.15}, 5, 1.0, 0.0},      // (1 − q⁻¹)(1 − 0.6065 q⁻¹)
      ArxModel{{-1.10517}, {-0.10517}, 3, 1.0, 0.0},               // pole at e^0.1
      ArxModel{{-2.2, 1.3}, {0.3, 0.1}, 2, 1.0, 0.0},              // unstable complex pair, |q| = 1.14
  };
  for (const ArxModel& m : models) {
    for (double lambda : {0.0, 0.7}) {
      INFO("a = [" << m.a[0] << ", …], d = " << m.delay << ", λ = " << lambda);
      const std::string plant = "[plant]\nplugin = \"arx\"\na = [" + std::to_string(m.a[0]) +
                                (m.a.size() > 1 ? ", " + std::to_string(m.a[1]) : "") + "]\nb = [" +
                                std::to_string(m.b[0]) + (m.b.size() > 1 ? ", " + std::to_string(m.b[1]) : "") +
                                "]\ndelay = " + std::to_string(m.delay) + "\n";
      const Experiment e = resolve(experiment(plant, "plugin = \"filtered_smith\"\nlambda = " + std::to_string(lambda) + "\n",
                                              "plugin = \"pid\"\nkp = 0.0\n"));
      const ArxModel& dm = e.design_model;
      const int n = dm.order(), d = dm.delay, T = 80;
      std::vector<double> u(T), y(T + d + 1, 0.0);
      for (int t = 0; t < T; ++t) u[std::size_t(t)] = std::sin(0.3 * t) + (t % 7 == 0 ? 1.0 : 0.0);
      for (int t = 0; t < T; ++t) {  // A y = q⁻⁽¹⁺ᵈ⁾ B' u
        double v = 0.0;
        for (int i = 1; i <= n; ++i) {
          if (t - i >= 0) v -= dm.a[std::size_t(i - 1)] * y[std::size_t(t - i)];
          const int k = t - d - i;
          if (k >= 0 && std::size_t(i - 1) < dm.b.size()) v += dm.b[std::size_t(i - 1)] * u[std::size_t(k)];
        }
        y[std::size_t(t)] = v;
      }
      auto p = make_predictor(e);
      for (int t = 0; t + d < T; ++t) {
        const Prediction& pr = (*p)->update(y[std::size_t(t)]);
        for (int i = 0; i <= d; ++i) {
          const double truth = y[std::size_t(t + i)];
          REQUIRE(pr.yhat[std::size_t(i)] == Approx(truth).margin(1e-9 * std::max(1.0, std::fabs(truth))));
        }
        (*p)->advance(u[std::size_t(t)]);
      }
    }
  }
}

TEST_CASE("imc and filtered_smith realizations reproduce their own outputs on random inputs") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {first_order_plant, "plugin = \"imc\"\nlambda = 0.6\norder = 3\n"},
      {second_order_plant, "plugin = \"imc\"\nfilter_num = [0.2, 0.1]\nfilter_den = [1.0, -0.7]\n"},
      {second_order_plant, "plugin = \"imc\"\n"},
      {first_order_plant, "plugin = \"filtered_smith\"\nlambda = 0.5\n"},
      {level_plant, "plugin = \"filtered_smith\"\nlambda = 0.8\n"},
      {unstable_plant, "plugin = \"filtered_smith\"\nlambda = 0.3\n"},
      {"[plant]\nplugin = \"arx\"\na = [-0.5]\nb = [1.0]\ndelay = 0\n", "plugin = \"filtered_smith\"\n"},
  };
  for (const auto& [plant, pred] : cases) {
    INFO(plant << pred);
    CHECK(realization_error(resolve(experiment(plant, pred, pi_controller))) < 1e-9);
  }
}

TEST_CASE("integrating plant, load step: smith + PI keeps an offset, filtered_smith + PI removes it") {
  const Experiment sp = resolve(experiment(level_plant, "plugin = \"smith\"\n", level_pi, level_load, 600));
  const Experiment fs = resolve(experiment(level_plant, "plugin = \"filtered_smith\"\nlambda = 0.8\n", level_pi, level_load, 600));
  const ExactAnalysis a = analyze_exactly(sp, ExactDepth::exact);
  const ExactAnalysis b = analyze_exactly(fs, ExactDepth::exact);
  REQUIRE(a.linear());
  REQUIRE(b.linear());
  // the Smith predictor: not internally stable (its model integrates u open loop), and the outputs keep
  // an offset of K θ per unit load at the input (0.02 · 10)
  CHECK_FALSE(a.stable);
  CHECK(std::fabs(a.offset_load) == Approx(0.2).epsilon(1e-6));
  // the filtered Smith predictor: internally stable, and no offset
  CHECK(b.stable);
  CHECK(b.spectral_radius < 1.0);
  CHECK(std::fabs(b.offset_load) < 1e-9);
  // the runs agree: 550 samples after the load, y is back at its set point (0)
  const RunResult r = run(fs);
  REQUIRE(r.status.ok());
  CHECK(std::fabs(r.trace.column("y").back()) < 1e-6);
  CHECK(std::fabs(std::fabs(run(sp).trace.column("y").back()) - 0.2 * 0.2) < 1e-3);  // K θ |load| = 0.04
  // and its G_F is the predictor filter, 1 − q⁻ᵈ F_r vanishing twice at q = 1: F_r(1) = 1
  const nlohmann::json an = analyze_predictor(fs);
  CHECK(an["gf"]["dc_gain"].get<double>() == Approx(1.0).margin(1e-9));
  CHECK(an["cancelled_poles"].size() == 2);
}

TEST_CASE("unstable FOPDT: filtered_smith + PI is stable by the exact analysis and bounded over 1e5 samples") {
  const std::string noise = "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n";
  const std::string rest = setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 200\nsize = 0.1\n";
  const Experiment fs = resolve(experiment(unstable_plant + noise, "plugin = \"filtered_smith\"\nlambda = 0.5\n",
                                           unstable_pi, rest, 100000));
  const ExactAnalysis a = analyze_exactly(fs, ExactDepth::exact);
  REQUIRE(a.linear());
  CHECK(a.stable);
  CHECK(std::fabs(a.offset_load) < 1e-9);
  CHECK(std::fabs(a.offset_setpoint) < 1e-9);
  const double sd_e = std::sqrt(a.variance[ClosedLoop::Output::e]), sd_u = std::sqrt(a.variance[ClosedLoop::Output::u]),
               sd_pred = std::sqrt(a.variance[ClosedLoop::Output::pred]);
  REQUIRE(std::isfinite(sd_e));
  REQUIRE(std::isfinite(sd_u));
  REQUIRE(std::isfinite(sd_pred));
  const RunResult r = run(fs);
  REQUIRE(r.status.ok());
  // bounded: after the transients, every signal stays within a few stationary standard deviations of where it
  // settles (y at 1, u at 1 − 0.1 = 0.9 for K = 1, ŷ(t+d|t) at 1); 10⁵ Gaussian samples stay within 5 of them
  const auto& y = r.trace.column("y");
  const auto& u = r.trace.column("u");
  const auto& yhat = r.trace.column("yhat");
  double worst_e = 0.0, worst_u = 0.0, worst_yhat = 0.0;
  for (std::size_t t = 1000; t < y.size(); ++t) {
    worst_e = std::max(worst_e, std::fabs(1.0 - y[t]));
    worst_u = std::max(worst_u, std::fabs(0.9 - u[t]));
    worst_yhat = std::max(worst_yhat, std::fabs(1.0 - yhat[t]));
  }
  CHECK(worst_e < 6.0 * sd_e);
  CHECK(worst_u < 6.0 * sd_u);
  CHECK(worst_yhat < 6.0 * (sd_e + sd_pred));
  CHECK(largest_abs(u) < 1e3);
  // the Smith predictor runs the unstable model open loop: the exact analysis finds the loop unstable
  const Experiment sp = resolve(experiment(unstable_plant + noise, "plugin = \"smith\"\n", unstable_pi, rest, 100000));
  CHECK_FALSE(analyze_exactly(sp, ExactDepth::stability).stable);
  CHECK_FALSE(run(sp).status.ok());
}
