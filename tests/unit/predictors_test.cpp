// The Kalman predictors and predictive controllers in closed loop, against
// the paper's claims (Remark 2, Eq. 26 vs 30 in Fig. 5, "Perfect modeling,
// no noise", minimum variance).
#include "test_support.hpp"

#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace delaylab;
using namespace delaylab::test;

namespace {
const std::string& pi = pi_controller;
const std::string& setpoint = setpoint_step;
const std::string load = "[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n";
const std::string noisy_first = std::string(first_order_plant) +
                                "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";
}  // namespace

TEST_CASE("Remark 2: noise-free, perfect model, KFP with Rw/Rv → 0 + PI equals SP + PI") {
  for (const char* mode : {"steady-state", "time-varying"}) {
    const std::string kfp = std::string("plugin = \"kfp\"\nrw_over_rv = 0.0\nmode = \"") + mode + "\"\n";
    const RunResult k = run(resolve(experiment(first_order_plant, kfp, pi, setpoint)));
    const RunResult s = run(resolve(experiment(first_order_plant, "plugin = \"smith\"\n", pi, setpoint)));
    REQUIRE(k.status.ok());
    REQUIRE(s.status.ok());
    const auto& yk = k.trace.column("y");
    const auto& ys = s.trace.column("y");
    for (std::size_t t = 0; t < yk.size(); ++t) REQUIRE(yk[t] == Approx(ys[t]).margin(1e-9));
  }
}

TEST_CASE("predictive control, second-order plant, no noise: y follows y* exactly, d + 1 samples late") {
  const std::string sp = "[setpoint]\nsteps = [{ at = 10, value = 1.0 }, { at = 60, value = -0.5 }]\n";
  for (const char* predictor : {"plugin = \"kfp\"\nrw_over_rv = 0.01\n", "plugin = \"smith\"\n",
                                "plugin = \"mkfp\"\nrw_over_rv = 0.01\n"})
    for (const char* controller : {"plugin = \"predictive\"\n", "plugin = \"incremental_predictive\"\n"}) {
      const RunResult r = run(resolve(experiment(second_order_plant, predictor, controller, sp, 120)));
      REQUIRE(r.status.ok());
      const auto& y = r.trace.column("y");
      const auto& ysp = r.trace.column("y_sp");
      for (std::size_t t = 4; t < y.size(); ++t) REQUIRE(y[t] == Approx(ysp[t - 4]).margin(1e-9));
    }
}

TEST_CASE("Fig. 5 / Eq. 26 vs 30: MKFP + PI removes the offset of a 0.4 load step, KFP + PI keeps one") {
  const Experiment ek = resolve(experiment(first_order_plant, "plugin = \"kfp\"\nrw_over_rv = 0.01\n", pi,
                                           setpoint + load + "[metrics]\noffset_samples = 50\n", 400));
  const Experiment em = resolve(experiment(first_order_plant, "plugin = \"mkfp\"\nrw_over_rv = 0.01\n", pi,
                                           setpoint + load + "[metrics]\noffset_samples = 50\n", 400));
  const Metrics mk = compute_metrics(run(ek).trace, metrics_window(ek));
  const Metrics mm = compute_metrics(run(em).trace, metrics_window(em));
  CHECK(std::fabs(mm.at("offset")) < 1e-3);
  CHECK(std::fabs(mk.at("offset")) > 0.1);
  // raising Rw/Rv reduces the KFP's offset but does not remove it
  const Experiment ek2 = resolve(experiment(first_order_plant, "plugin = \"kfp\"\nrw_over_rv = 1.0\n", pi,
                                            setpoint + load + "[metrics]\noffset_samples = 50\n", 400));
  const Metrics mk2 = compute_metrics(run(ek2).trace, metrics_window(ek2));
  CHECK(std::fabs(mk2.at("offset")) < std::fabs(mk.at("offset")));
  CHECK(std::fabs(mk2.at("offset")) > 0.01);
}

TEST_CASE("Eq. 32 with the MKFP is offset-free after a load step, and Eq. 31 is not") {
  const std::string mkfp = "plugin = \"mkfp\"\nrw_over_rv = 0.01\n";
  const std::string rest = setpoint + load + "[metrics]\noffset_samples = 50\n";
  const Experiment inc = resolve(experiment(first_order_plant, mkfp, "plugin = \"incremental_predictive\"\n", rest, 400));
  const Experiment dead = resolve(experiment(first_order_plant, "plugin = \"kfp\"\nrw_over_rv = 0.01\n",
                                             "plugin = \"predictive\"\n", rest, 400));
  CHECK(std::fabs(compute_metrics(run(inc).trace, metrics_window(inc)).at("offset")) < 1e-6);
  CHECK(std::fabs(compute_metrics(run(dead).trace, metrics_window(dead)).at("offset")) > 0.05);
}

TEST_CASE("tuned to the true noise ratio, the KFP predicts y(t+d) better than the Smith predictor") {
  // true Rw/Rv = 0.001/0.1; long open-loop-stable runs under PI, fixed seed
  const std::string kfp = "plugin = \"kfp\"\nrw_over_rv = 0.01\n";
  const Experiment ek = resolve(experiment(noisy_first, kfp, pi, "", 20000));
  const Experiment es = resolve(experiment(noisy_first, "plugin = \"smith\"\n", pi, "", 20000));
  const double vk = compute_metrics(run(ek).trace, metrics_window(ek)).at("var_pred");
  const double vs = compute_metrics(run(es).trace, metrics_window(es)).at("var_pred");
  // the measured y(t+d) carries Rv = 0.1 either way; the SP adds the
  // measurement noise of y(t) once more, the KFP filters it
  CHECK(vk < 0.8 * vs);
  CHECK(vk > 0.1);  // never below the measurement noise itself
}

TEST_CASE("the MKFP records its disturbance estimate, which settles at c·ξ for the first-order plant") {
  const Experiment e = resolve(experiment(first_order_plant, "plugin = \"mkfp\"\nrw_over_rv = 0.01\n",
                                          "plugin = \"pid\"\nkp = 0.0\n",
                                          "[[disturbance]]\nplugin = \"step\"\nat = 20\nsize = 0.4\n", 600));
  const RunResult r = run(e);
  REQUIRE(r.status.ok());
  const auto& est = r.trace.column("disturbance");
  CHECK(est[10] == Approx(0.0).margin(1e-12));
  CHECK(est.back() == Approx(0.9329 * 0.4).epsilon(1e-3));
}

TEST_CASE("time-varying and steady-state KFP agree once the gain has converged") {
  const std::string tv = "plugin = \"kfp\"\nrw_over_rv = 0.05\nmode = \"time-varying\"\n";
  const std::string ss = "plugin = \"kfp\"\nrw_over_rv = 0.05\n";
  const RunResult a = run(resolve(experiment(noisy_first, tv, pi, setpoint, 3000)));
  const RunResult b = run(resolve(experiment(noisy_first, ss, pi, setpoint, 3000)));
  const auto& ya = a.trace.column("yhat");
  const auto& yb = b.trace.column("yhat");
  CHECK(std::fabs(ya[10] - yb[10]) > 1e-6);          // they differ at the start (M(0) = I)
  CHECK(ya.back() == Approx(yb.back()).margin(1e-6));  // and meet
}

TEST_CASE("dense and structured implementations give the same closed loop") {
  for (const char* plugin : {"kfp", "mkfp"})
    for (const char* mode : {"steady-state", "time-varying"}) {
      const std::string base = std::string("plugin = \"") + plugin + "\"\nrw_over_rv = 0.01\nmode = \"" + mode + "\"\n";
      const RunResult a = run(resolve(experiment(noisy_first, base + "implementation = \"dense\"\n", pi, setpoint, 2000)));
      const RunResult b = run(resolve(experiment(noisy_first, base, pi, setpoint, 2000)));
      const auto& ua = a.trace.column("u");
      const auto& ub = b.trace.column("u");
      for (std::size_t t = 0; t < ua.size(); ++t) REQUIRE(ua[t] == Approx(ub[t]).margin(1e-9));
    }
}

TEST_CASE("predictive controllers refuse a design model with b1 = 0") {
  const std::string plant = "[plant]\nplugin = \"arx\"\na = [-0.5, 0.1]\nb = [0.0, 1.0]\ndelay = 2\n";
  try {
    resolve(experiment(plant, "plugin = \"smith\"\n", "plugin = \"predictive\"\n"));
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("controller.b") && Catch::Contains("b1 = 0"));
  }
}
