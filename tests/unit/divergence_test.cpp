// A loop that diverges is a failed run, never a finite metric: the engine
// stops it where |y| or |u| passes the divergence bound (engine.hpp), and the
// metrics of values that overflowed are infinite, not zero (metrics.hpp).
#include "test_support.hpp"

#include "metrics.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace delaylab;
using namespace delaylab::test;

namespace {
const std::string smith = "plugin = \"smith\"\n";
}

TEST_CASE("a diverging loop stops where |y| or |u| passes the bound, naming sample, signal and plugin") {
  // Kp = −40: ten times the gain margin of the paper's Smith + PI loop
  const std::string plant = first_order_plant;
  const std::string ctrl = "plugin = \"pid\"\nkp = -40\nti = 14.2\n";
  const Experiment e = resolve(experiment(plant, smith, ctrl, setpoint_step));
  const RunResult r = run(e);
  REQUIRE(r.status.code == RunStatus::Code::diverged);
  CHECK(r.trace.samples == r.status.sample);
  // the derived bound: 10^6 × max(1, |y*|, |ξ|) = 10^6 here
  const auto& y = r.trace.column("y");
  const auto& u = r.trace.column("u");
  for (long t = 0; t < r.trace.samples; ++t) {
    REQUIRE(std::fabs(y[std::size_t(t)]) <= 1e6);
    REQUIRE(std::fabs(u[std::size_t(t)]) <= 1e6);
  }
  CHECK((r.status.signal == "y" || r.status.signal == "u"));
  CHECK(r.status.plugin == (r.status.signal == "y" ? "plant 'arx'" : "controller 'pid'"));
  CHECK_THAT(r.status.message, Catch::Contains("sample " + std::to_string(r.status.sample)) &&
                                   Catch::Contains("divergence bound 1e+06"));
  // the sample where it stopped is the first past the bound: a run without bound goes on
  const RunResult free = run(resolve(experiment(plant, smith, ctrl, setpoint_step), {"experiment.divergence_bound=1e300"}));
  REQUIRE(free.trace.samples > r.status.sample);
  const long s = r.status.sample;
  const double ys = free.trace.column("y")[std::size_t(s)], us = free.trace.column("u")[std::size_t(s)];
  CHECK((std::fabs(ys) > 1e6 || std::fabs(us) > 1e6));
  CHECK((r.status.signal == "y") == (std::fabs(ys) > 1e6));
}

TEST_CASE("the divergence bound follows the set point and ξ, or the experiment's own value") {
  // a stable loop with a large set point: |y| ≈ 2·10^6 is not divergence when y* = 2·10^6
  const std::string plant = first_order_plant;
  const std::string pi = pi_controller;
  const Experiment big = resolve(experiment(plant, smith, pi, "[setpoint]\nsteps = [{ at = 10, value = 2e6 }]\n"));
  CHECK(run(big).status.ok());
  // a given bound below the response ends the run
  const RunResult low = run(resolve(experiment(plant, smith, pi, setpoint_step), {"experiment.divergence_bound=0.5"}));
  // u(10) = Kp (1 + 1/Ti) ≈ −1.46 at the set-point step, before y moves
  REQUIRE(low.status.code == RunStatus::Code::diverged);
  CHECK(low.status.signal == "u");
  CHECK(low.status.sample == 10);
  CHECK(low.status.plugin == "controller 'pid'");
}

TEST_CASE("metrics of values that overflowed are infinite, not zero") {
  Trace tr;
  tr.names.assign(Trace::fixed_names.begin(), Trace::fixed_names.end());
  tr.samples = 100;
  tr.columns.assign(tr.names.size(), std::vector<double>(100, 0.0));
  for (long t = 0; t < 100; ++t) {
    const double big = std::pow(10.0, 200.0 + 1.0 * double(t));  // finite, its square is not
    tr.columns[Trace::c_y][std::size_t(t)] = big;
    tr.columns[Trace::c_u][std::size_t(t)] = -big;
  }
  const Metrics m = compute_metrics(tr, MetricsWindow{0, 100, 10, 0});
  CHECK(std::isinf(m.at("var_e")));
  CHECK(std::isinf(m.at("var_u")));
  CHECK(std::isinf(m.at("ise")));
  CHECK(!(m.at("var_du") < std::numeric_limits<double>::max()));
}
