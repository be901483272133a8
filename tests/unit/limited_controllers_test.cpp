// Output limits on the paper's predictive laws (Eqs. 31 and 32, issue 26):
// `u_min`/`u_max` clamp u, the laws keep the applied input in their memory
// (their anti-windup), and a limited law says it is not linear, so that its
// cells run by Monte Carlo.
#include "test_support.hpp"

#include "closed_loop.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

const std::vector<std::string> predictive_laws = {"predictive", "incremental_predictive"};

std::string controller(const std::string& law, const std::string& limits) {
  return "plugin = \"" + law + "\"\n" + limits;
}

}  // namespace

TEST_CASE("predictive laws with limits: not linear, say why, run within the limits") {
  for (const char* plant : {first_order_plant, second_order_plant}) {
    for (const auto& law : predictive_laws) {
      const std::string toml = experiment(plant, "plugin = \"kfp\"\nrw_over_rv = 1.0\n", controller(law, ""),
                                          setpoint_step + "[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n");
      INFO(law << "\n" << toml);
      REQUIRE(compose_closed_loop(resolve(toml)).not_linear.empty());  // without limits: linear
      const Experiment limited = resolve(toml, {"controller.u_min=-0.3", "controller.u_max=0.3"});
      const Composition none = compose_closed_loop(limited);
      CHECK_FALSE(none.loop);
      REQUIRE(none.not_linear.size() == 1);
      CHECK(none.not_linear[0].find("controller '" + law + "'") != std::string::npos);
      CHECK(none.not_linear[0].find("limited to [u_min, u_max]") != std::string::npos);
      const RunResult r = run(limited);
      REQUIRE(r.status.ok());
      bool reached_a_limit = false;
      for (double u : r.trace.column("u")) {
        CHECK((u >= -0.3 && u <= 0.3));
        reached_a_limit = reached_a_limit || std::fabs(std::fabs(u) - 0.3) < 1e-15;
      }
      CHECK(reached_a_limit);  // the limits were active, not just declared
    }
  }
}

TEST_CASE("predictive laws keep the applied input: deadbeat again right after a saturation") {
  // A perfect model and no noise: the Smith predictor's ŷ(t+i|t) are the true
  // future outputs, so whenever u(t) is inside the limits Eqs. 31 and 32 place
  // y(t+d+1) on the set point exactly, provided the u (or Δu) history they
  // read is the one the plant received. A history of the unclamped values
  // would miss it on the first samples after each saturation.
  const int d = 3;
  for (const auto& law : predictive_laws) {
    const std::string toml =
        experiment(second_order_plant, "plugin = \"smith\"\n", controller(law, "u_min = -0.5\nu_max = 0.5\n"),
                   "[setpoint]\nsteps = [{ at = 10, value = 1.0 }, { at = 150, value = -1.0 }]\n");
    INFO(law);
    const RunResult r = run(resolve(toml));
    REQUIRE(r.status.ok());
    const std::vector<double>& u = r.trace.column("u");
    const std::vector<double>& y = r.trace.column("y");
    const std::vector<double>& ysp = r.trace.column("y_sp");
    int saturated = 0, checked_after_saturation = 0;
    for (std::size_t t = 0; t + d + 1 < u.size(); ++t) {
      if (std::fabs(u[t]) >= 0.5) {
        ++saturated;
        continue;
      }
      if (t > 0 && std::fabs(u[t - 1]) >= 0.5) ++checked_after_saturation;
      INFO("t = " << t << ": u(t) = " << u[t] << ", y(t+d+1) = " << y[t + d + 1] << ", y*(t) = " << ysp[t]);
      CHECK(std::fabs(y[t + d + 1] - ysp[t]) < 1e-9);
    }
    CHECK(saturated >= 2);  // both set-point steps saturate u
    CHECK(checked_after_saturation >= 2);
  }
}

TEST_CASE("incremental_predictive does not wind up: u leaves the limit at once") {
  // The first-order plant's gain is −0.1717/(1 − 0.9321) ≈ −2.53: y* = 1 needs
  // u ≈ −0.395, beyond u_min = −0.2, so u sits on the limit with a persisting
  // error until y* returns to 0 at t = 200. An integrator of the unclamped Δu
  // would have run far past the limit (about −2.9 a sample) and would take as
  // long to come back; the applied u leaves the limit at once.
  const std::string toml = experiment(first_order_plant, "plugin = \"smith\"\n",
                                      controller("incremental_predictive", "u_min = -0.2\n"),
                                      "[setpoint]\nsteps = [{ at = 10, value = 1.0 }, { at = 200, value = 0.0 }]\n", 400);
  const RunResult r = run(resolve(toml));
  REQUIRE(r.status.ok());
  const std::vector<double>& u = r.trace.column("u");
  CHECK(u[199] == -0.2);  // on the limit until the set point returns
  CHECK(u[200] > -0.2);   // and off it at the first sample after
  CHECK(std::fabs(u[399]) < 1e-9);  // back at rest: y* = 0 needs u = 0
}

TEST_CASE("predictive laws refuse inverted limits, naming u_max") {
  for (const auto& law : predictive_laws) {
    INFO(law);
    try {
      resolve(experiment(first_order_plant, "plugin = \"kfp\"\n", controller(law, "u_min = 1\nu_max = 0\n")));
      FAIL("accepted");
    } catch (const std::exception& e) {
      CHECK(std::string(e.what()).find("u_max must be greater than u_min") != std::string::npos);
    }
  }
}
