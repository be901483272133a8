// The engine loop with the first plugins against the paper's difference
// equations and identities (Eqs. 16, 20, 21).
#include "test_support.hpp"

#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace delaylab;
using namespace delaylab::test;

namespace {
const std::string smith = "plugin = \"smith\"\n";
const std::string& pi = pi_controller;
const std::string open_loop = "plugin = \"pid\"\nkp = 0.0\n";
const std::string no_pred = "plugin = \"none\"\n";
const std::string& setpoint = setpoint_step;
}  // namespace

TEST_CASE("arx plant follows the paper's difference equations sample by sample") {
  for (int which = 0; which < 2; ++which) {
    const Experiment e = resolve(experiment(which == 0 ? first_order_plant : second_order_plant, no_pred, open_loop));
    const RandomStream rng(1);
    auto plant = PluginRegistry::create<Plant>(*e.plant.entry, BuildContext{e.plant.params, nullptr, rng, 200});
    std::vector<double> y(200), u(200), xi(200);
    for (std::size_t t = 0; t < 200; ++t) {
      u[t] = std::sin(0.1 * double(t)) + (t % 17 == 0 ? 1.0 : 0.0);
      xi[t] = t >= 50 ? 0.3 : 0.0;
    }
    for (std::size_t t = 0; t < 200; ++t) {
      const Measurement meas = plant->measure(xi[t]);
      plant->advance(u[t]);
      // independent: the difference equation with y(t) on the left
      double ref;
      auto Y = [&](std::size_t k) { return k <= t && t - k < 200 && k <= t ? y[t - k] : 0.0; };
      auto U = [&](std::size_t k) { return k <= t ? u[t - k] : 0.0; };
      if (which == 0)
        ref = 0.9321 * Y(1) - 0.1717 * U(4) + 0.9329 * xi[t];
      else
        ref = 1.8954 * Y(1) - 0.8981 * Y(2) + 0.7975 * U(4) - 0.7758 * U(5) + xi[t];
      y[t] = ref;
      REQUIRE(meas.y == Approx(ref).margin(1e-10));
      REQUIRE(meas.y_true == meas.y);  // no measurement noise
    }
  }
}

TEST_CASE("open-loop steady states for the paper's disturbance steps: 5.49 and 37.0") {
  const std::string d1 = "[[disturbance]]\nplugin = \"step\"\nat = 0\nsize = 0.4\n";
  const std::string d2 = "[[disturbance]]\nplugin = \"step\"\nat = 0\nsize = 0.1\n";
  const RunResult r1 = run(resolve(experiment(first_order_plant, no_pred, open_loop, d1, 400)));
  const RunResult r2 = run(resolve(experiment(second_order_plant, no_pred, open_loop, d2, 20000)));
  REQUIRE(r1.status.ok());
  REQUIRE(r2.status.ok());
  CHECK(r1.trace.column("y").back() == Approx(5.49).margin(0.01));
  CHECK(r2.trace.column("y").back() == Approx(37.0).margin(0.1));
}

// The paper's PI suits the first-order plant only: on the second-order plant
// the loop diverges, which the identities below must not stop.
const std::vector<std::string> no_divergence_bound = {"experiment.divergence_bound=1e300"};

TEST_CASE("noise-free perfect-model Smith predictor: ŷ(t+d|t) = y(t+d) exactly") {
  for (const char* plant : {first_order_plant, second_order_plant}) {
    const RunResult r = run(resolve(experiment(plant, smith, pi, setpoint), no_divergence_bound));
    REQUIRE(r.status.ok());
    const auto& y = r.trace.column("y");
    const auto& yhat = r.trace.column("yhat");
    for (std::size_t t = 0; t + 3 < y.size(); ++t) REQUIRE(yhat[t] == Approx(y[t + 3]).margin(1e-12));
  }
}

TEST_CASE("noise-free Smith + PI equals the delay-free loop shifted by d (Eq. 21)") {
  for (int which = 0; which < 2; ++which) {
    const std::string plant = which == 0 ? first_order_plant : second_order_plant;
    const RunResult delayed = run(resolve(experiment(plant, smith, pi, setpoint), no_divergence_bound));
    // the controller on G_p alone: the same plant with d = 0, acting on y itself
    const RunResult free =
        run(resolve(experiment(plant, no_pred, pi, setpoint), {"plant.delay=0", no_divergence_bound[0]}));
    REQUIRE(delayed.status.ok());
    REQUIRE(free.status.ok());
    const auto& yd = delayed.trace.column("y");
    const auto& yf = free.trace.column("y");
    const auto& ud = delayed.trace.column("u");
    const auto& uf = free.trace.column("u");
    for (std::size_t t = 0; t < yd.size(); ++t) {
      REQUIRE(ud[t] == Approx(uf[t]).margin(1e-12));
      REQUIRE(yd[t] == Approx(t >= 3 ? yf[t - 3] : 0.0).margin(1e-12));
    }
    // the paper's PI (Kp < 0) suits the first-order plant's negative gain;
    // the second-order plant's gain is positive, so that loop diverges (the
    // identity above holds all the same)
    if (which == 0) CHECK(yd.back() == Approx(1.0).margin(1e-3));
  }
}

TEST_CASE("measurement and process noise have the declared variances") {
  const std::string plant = std::string(first_order_plant) +
                            "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";
  const RunResult r = run(resolve(experiment(plant, no_pred, open_loop, "", 100000)));
  REQUIRE(r.status.ok());
  const auto& y = r.trace.column("y");
  const auto& yt = r.trace.column("y_true");
  double sv = 0.0, st = 0.0;
  for (std::size_t t = 0; t < y.size(); ++t) {
    sv += (y[t] - yt[t]) * (y[t] - yt[t]);
    st += yt[t] * yt[t];
  }
  CHECK(sv / double(y.size()) == Approx(0.1).epsilon(0.02));
  // y_true = w filtered by 1/(1 − 0.9321 q⁻¹) (delayed): variance Rw/(1 − a²)
  CHECK(st / double(y.size()) == Approx(0.001 / (1 - 0.9321 * 0.9321)).epsilon(0.1));
}

TEST_CASE("runs are reproducible from their key, and replicates differ") {
  const std::string plant = std::string(first_order_plant) + "measurement_noise_variance = 0.1\n";
  const Experiment e = resolve(experiment(plant, smith, pi, setpoint));
  const RunResult a = run(e, 0), b = run(e, 0), c = run(e, 1);
  CHECK(a.trace.column("y") == b.trace.column("y"));
  CHECK(a.trace.column("y") != c.trace.column("y"));
}

TEST_CASE("a non-finite value stops the run with sample, signal and plugin") {
  const std::string unstable =
      "[plant]\nplugin = \"arx\"\na = [-10.0]\nb = [1.0]\ndelay = 1\n"
      "[[disturbance]]\nplugin = \"step\"\nat = 0\nsize = 1.0\n";
  // the largest double as the bound: only an infinite |y| passes it
  const RunResult r = run(resolve(experiment(unstable, no_pred, open_loop, "", 2000),
                                  {"experiment.divergence_bound=1.7976931348623157e308"}));
  REQUIRE(r.status.code == RunStatus::Code::non_finite);
  CHECK(r.status.signal == "y");
  CHECK(r.status.plugin == "plant 'arx'");
  CHECK(r.status.sample > 300);
  CHECK(r.status.sample < 320);
  CHECK(r.trace.samples == r.status.sample);
  CHECK_THAT(r.status.message, Catch::Contains("sample " + std::to_string(r.status.sample)));
}

TEST_CASE("the trace has the documented columns, the Smith filter's y_f among them") {
  const RunResult r = run(resolve(experiment(first_order_plant, smith, pi, setpoint, 50)));
  CHECK(r.trace.names == std::vector<std::string>{"t", "y", "y_true", "y_sp", "u", "xi", "yhat", "y_f"});
  CHECK(r.trace.column("y_sp")[9] == 0.0);
  CHECK(r.trace.column("y_sp")[10] == 1.0);
}

TEST_CASE("exponential filter: α < 1 smooths the model error (Fig. 4)") {
  const std::string plant = std::string(first_order_plant) + "measurement_noise_variance = 0.1\n";
  const Experiment e1 = resolve(experiment(plant, smith, pi, setpoint, 2000));
  const Experiment e2 = resolve(experiment(plant, smith + "alpha = 0.3\n", pi, setpoint, 2000));
  const Metrics m1 = compute_metrics(run(e1).trace, metrics_window(e1));
  const Metrics m2 = compute_metrics(run(e2).trace, metrics_window(e2));
  CHECK(m2.at("var_du") < 0.5 * m1.at("var_du"));
}

TEST_CASE("pid: output limits with anti-windup") {
  const std::string limited = "plugin = \"pid\"\nkp = -1.36\nti = 14.2\nu_min = -1.0\nu_max = 1.0\n";
  const RunResult r = run(resolve(experiment(first_order_plant, smith, limited, setpoint, 400)));
  REQUIRE(r.status.ok());
  for (double u : r.trace.column("u")) REQUIRE(std::fabs(u) <= 1.0);
}
