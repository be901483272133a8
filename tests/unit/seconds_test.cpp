// Times in seconds (seconds.hpp): with a plant that gives its sample time,
// horizon, set-point, disturbance, metrics and plugin times may be written
// in seconds; they resolve to the same experiment as the same times in
// samples; a time that is not a whole number of samples, one given twice,
// and one for a plant without a sample time are refused at the key. Plots
// show the time in seconds, and summary.json records Ts.
#include "test_support.hpp"

#include "grid.hpp"

#include "cli_support.hpp"

#include <catch2/catch.hpp>

#include <sstream>

using namespace delaylab;
using namespace delaylab::test;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

const std::string plant = "[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 0.5\n";

std::string file(const std::string& experiment_keys, const std::string& controller_keys, const std::string& rest) {
  return "[experiment]\nname = \"t\"\n" + experiment_keys + plant + "[predictor]\nplugin = \"smith\"\n" +
         "[controller]\nplugin = \"pid\"\nkp = 0.5\n" + controller_keys + rest;
}

}  // namespace

TEST_CASE("times in seconds resolve to the same experiment as in samples") {
  const Experiment s = resolve(file("horizon_s = 100.0\n", "ti_s = 10.0\ntd_s = 0.25\n",
                                    "[setpoint]\nsteps = [{ at_s = 5.0, value = 1.0 }, { at_s = 60, value = 0.0 }]\n"
                                    "[[disturbance]]\nplugin = \"step\"\nat_s = 50.0\n"
                                    "[[disturbance]]\nplugin = \"ramp\"\nat_s = 20.0\nslope_per_s = 0.01\nduration_s = 5.0\n"
                                    "[metrics]\nstart_s = 2.5\nend_s = 90.0\noffset_s = 10.0\n"));
  const Experiment k = resolve(file("samples = 200\n", "ti = 20.0\ntd = 0.5\n",
                                    "[setpoint]\nsteps = [{ at = 10, value = 1.0 }, { at = 120, value = 0.0 }]\n"
                                    "[[disturbance]]\nplugin = \"step\"\nat = 100\n"
                                    "[[disturbance]]\nplugin = \"ramp\"\nat = 40\nslope = 0.005\nduration = 10\n"
                                    "[metrics]\nstart = 5\nend = 180\noffset_samples = 20\n"));
  CHECK(s.to_json() == k.to_json());
  CHECK(s.samples == 200);
  CHECK(s.controller.params.number("ti") == 20.0);
  CHECK(s.disturbances[1].params.number("slope") == 0.005);
  CHECK(s.metrics.offset_samples == 20);
  const RunResult a = test::run(s), b = test::run(k);
  CHECK(a.trace.column("y") == b.trace.column("y"));
}

TEST_CASE("a time in seconds in a grid axis and in --set is converted too") {
  const std::string axis = "[grid]\n\"disturbance[0].at_s\" = [10.0, 20.5]\n";
  const Grid grid = expand_grid(ExperimentDocument::parse_string(
      file("horizon_s = 100.0\n", "", "[[disturbance]]\nplugin = \"step\"\n" + axis), "grid.toml"));
  CHECK(grid.cells[0].document().resolve(registry()).disturbances[0].params.integer("at") == 20);
  CHECK(grid.cells[1].document().resolve(registry()).disturbances[0].params.integer("at") == 41);
  // at and at_s both in every cell: refused, naming the grid key
  const Grid both = expand_grid(ExperimentDocument::parse_string(
      file("horizon_s = 100.0\n", "", "[[disturbance]]\nplugin = \"step\"\nat = 0\n" + axis), "grid.toml"));
  CHECK_THROWS_WITH(both.cells[0].document().resolve(registry()),
                    StartsWith("grid key \"disturbance[0].at_s\"") && Contains("disturbance[0].at_s: give at or at_s, not both"));
  CHECK(resolve(file("horizon_s = 100.0\n", "", ""), {"controller.ti_s=4.0"}).controller.params.number("ti") == 8.0);
}

TEST_CASE("a time that is not a whole number of samples is refused, with the nearest valid ones") {
  CHECK_THROWS_WITH(resolve(file("horizon_s = 100.0\n", "", "[[disturbance]]\nplugin = \"step\"\nat_s = 50.2\n")),
                    StartsWith("test.toml:17:8: disturbance[0].at_s: 50.2 s is not a whole number of samples of Ts = 0.5 s") &&
                        Contains("the nearest valid times are 50 s and 50.5 s (samples 100 and 101)"));
  CHECK_THROWS_WITH(resolve(file("horizon_s = 100.2\n", "", "")), StartsWith("test.toml:3:13: experiment.horizon_s: 100.2 s"));
  CHECK_THROWS_WITH(resolve(file("samples = 100\n", "", "[setpoint]\nsteps = [{ at_s = 0.3, value = 1.0 }]\n")),
                    Contains("setpoint.steps[0].at_s: 0.3 s is not a whole number") && Contains("0 s and 0.5 s"));
  // a number of samples that need not be whole (the PID's Ti) is simply divided
  CHECK(resolve(file("samples = 100\n", "ti_s = 3.3\n", "")).controller.params.number("ti") == Approx(6.6));
}

TEST_CASE("a time given twice, or without a sample time, is refused at the key") {
  CHECK_THROWS_WITH(resolve(file("samples = 100\nhorizon_s = 50.0\n", "", "")),
                    StartsWith("test.toml:4:13: experiment.horizon_s: give samples or horizon_s, not both"));
  const std::string arx = "[experiment]\nname = \"t\"\nsamples = 100\n" + std::string(first_order_plant) +
                          "[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller +
                          "[[disturbance]]\nplugin = \"step\"\nat_s = 5.0\n";
  CHECK_THROWS_WITH(resolve(arx), Contains("disturbance[0].at_s: a time in seconds needs the plant's sample time, and "
                                           "plant 'arx' gives none; give at in samples"));
  // a key in seconds that stands for no parameter in samples is an unknown key, as any other
  CHECK_THROWS_WITH(resolve(file("samples = 100\n", "kp_s = 1.0\n", "")), Contains("controller.kp_s: unknown parameter"));
}

TEST_CASE("a run of a plant with a sample time: plots in seconds, Ts in summary.json") {
  const Scratch scratch("seconds");
  const fs::path f = scratch.write(
      "s.toml", file("horizon_s = 20.0\n", "ti_s = 10.0\n",
                     "[setpoint]\nsteps = [{ at_s = 2.0, value = 1.0 }]\n"
                     "[[plot]]\nname = \"response\"\nkind = \"timeseries\"\n"));
  const CliResult r = run_cli(scratch, "run '" + f.string() + "' --out '" + (scratch.dir / "out").string() + "' -q");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const nlohmann::json summary = nlohmann::json::parse(slurp(scratch.dir / "out" / "summary.json"));
  CHECK(summary["experiment"]["experiment"]["sample_time_s"] == 0.5);
  CHECK(summary["experiment"]["experiment"]["samples"] == 40);
  std::istringstream csv(slurp(scratch.dir / "out" / "response.csv"));
  std::string header, row;
  std::getline(csv, header);
  CHECK(header.rfind("t_s,", 0) == 0);
  for (int k = 0; k < 40 && std::getline(csv, row); ++k) CHECK(std::stod(row.substr(0, row.find(','))) == 0.5 * k);
}
