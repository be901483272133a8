// Reusing plugin instances from one run to the next (PluginBase::restart,
// Engine::run_into with a Workspace) must not change a single number: a run
// in a reused workspace gives the same trace, bit for bit, as the same run in
// a new one. Checked for every cell of every experiment file we ship, for
// every plugin of ours (the test fails when a plugin is not covered), and for
// a plugin that does not restart (built anew every run). Runs in lanes
// (Engine::run_lanes, <delaylab/lanes.hpp>) are checked the same way: each
// lane bit for bit the same run alone, for every shipped cell and plugin.
#include "test_support.hpp"

#include "grid.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;
namespace fs = std::filesystem;

namespace {

// Bit-for-bit equality, NaN included.
bool same_bits(const Trace& a, const Trace& b) {
  if (a.names != b.names || a.samples != b.samples || a.columns.size() != b.columns.size()) return false;
  for (std::size_t c = 0; c < a.columns.size(); ++c)
    if (a.columns[c].size() != b.columns[c].size() ||
        (!a.columns[c].empty() &&  // memcmp of an empty vector's null data is undefined
         std::memcmp(a.columns[c].data(), b.columns[c].data(), a.columns[c].size() * sizeof(double)) != 0))
      return false;
  return true;
}

std::vector<fs::path> experiment_files() {
  std::vector<fs::path> files;
  for (const char* dir : {"/experiments/examples", "/experiments/walgama1989", "/experiments/studies", "/experiments/batch"})
    for (const auto& f : fs::directory_iterator(fs::path(DELAYLAB_SOURCE_DIR) / fs::path(dir).relative_path()))
      if (f.path().extension() == ".toml") files.push_back(f.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Replicates 0 … 3, then 4 … 7, in lanes in `lanes` (reused from cell to
// cell): run_lanes runs them when every one of them runs well alone, and then
// each lane's trace is bit for bit its run's alone.
void check_lanes(const Engine& engine, std::size_t c, LaneWorkspace& lanes) {
  for (const std::uint64_t first : {0u, 4u}) {
    std::array<std::uint64_t, lane_width> keys;
    std::vector<RunResult> alone;
    bool all_ok = true;
    for (std::size_t k = 0; k < lane_width; ++k) {
      keys[k] = engine.run_key(c, first + k);
      alone.push_back(engine.run(keys[k]));
      all_ok = all_ok && alone.back().status.ok();
    }
    INFO("replicates " << first << " … " << first + lane_width - 1);
    const bool ran = engine.run_lanes(keys, lanes);
    CHECK(ran == all_ok);
    if (!ran) continue;
    // the four runs' metrics in one pass (before any trace is made), then each trace
    const MetricsWindow window = metrics_window(engine.experiment());
    const std::array<Metrics, lane_width> metrics = compute_metrics(lanes, window);
    for (std::size_t k = 0; k < lane_width; ++k) {
      INFO("lane " << k);
      const Metrics own = compute_metrics(alone[k].trace, window);
      for (std::size_t i = 0; i < Metrics::count; ++i) {
        INFO("metric " << metric_names()[i] << ": " << metrics[k][i] << " in lanes, " << own[i] << " alone");
        CHECK(std::bit_cast<std::uint64_t>(metrics[k][i]) == std::bit_cast<std::uint64_t>(own[i]));
      }
      CHECK(same_bits(lanes.trace(k), alone[k].trace));
    }
  }
}

// Each cell's replicate 1 three ways: in a new workspace; after replicate 0 in
// the same workspace (restarted plugins); after another cell's run (plugins
// of another experiment in the workspace). Records the plugins seen.
void check_cells(const std::vector<ResolvedCell>& cells, std::set<std::string>& seen, const std::string& what) {
  Workspace reused;
  LaneWorkspace lanes;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Engine& engine = *cells[c].engine;
    const Experiment& e = engine.experiment();
    for (const PluginSpec* s : {&e.plant, &e.predictor, &e.controller}) seen.insert(s->entry->name);
    for (const auto& d : e.disturbances) seen.insert(d.entry->name);
    INFO(what << ", cell " << c);

    // a shipped cell either runs to the end or diverges (the unstable cells of a
    // stability study); a diverged run rebuilds its plugins, and must be the same too
    const RunResult fresh = engine.run(engine.run_key(c, 1));
    REQUIRE((fresh.status.ok() || fresh.status.code == RunStatus::Code::diverged));
    const RunStatus first = engine.run_into(engine.run_key(c, 0), reused);
    REQUIRE((first.ok() || first.code == RunStatus::Code::diverged));
    CHECK(engine.run_into(engine.run_key(c, 1), reused).code == fresh.status.code);
    CHECK(same_bits(reused.trace(), fresh.trace));
    check_lanes(engine, c, lanes);
  }
  // and once more for the first cell, whose plugins are no longer in the workspace
  if (cells.size() > 1) {
    const Engine& engine = *cells.front().engine;
    const RunResult fresh = engine.run(engine.run_key(0, 1));
    REQUIRE(engine.run_into(engine.run_key(0, 1), reused).ok());
    CHECK(same_bits(reused.trace(), fresh.trace));
  }
}

}  // namespace

TEST_CASE("a reused workspace, and runs in lanes, give the same runs as a new one, for every shipped experiment and plugin") {
  std::set<std::string> seen;
  for (const fs::path& file : experiment_files()) {
    ExperimentDocument doc = ExperimentDocument::parse_file(file);
    doc.apply_reduced();
    const Grid grid = expand_grid(doc);
    check_cells(resolve_cells(grid, registry()), seen, file.filename().string());
  }

  // the plugins no shipped experiment uses, on the paper's first-order plant
  const std::string more = experiment(
      std::string(first_order_plant) + "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n", "plugin = \"kfp\"\n",
      pi_controller,
      "[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n"
      "[[disturbance]]\nplugin = \"sine\"\namplitude = 0.2\nperiod = 40\n"
      "[[disturbance]]\nplugin = \"ramp\"\nat = 50\nslope = 0.01\nduration = 100\n"
      "[[disturbance]]\nplugin = \"random_steps\"\nrate = 0.05\n"
      "[[disturbance]]\nplugin = \"random_walk\"\nvariance = 0.0001\n"
      "[[disturbance]]\nplugin = \"ar1\"\nphi = 0.9\nvariance = 0.01\n"
      "[[disturbance]]\nplugin = \"arma\"\na = [-1.2, 0.5]\nc = [0.3]\nnoise_variance = 0.001\n"
      "[[disturbance]]\nplugin = \"drift\"\nslope = 0.001\nearliest = 100\nlatest = 400\n"
      "[grid]\n\"predictor.mode\" = [\"time-varying\", \"steady-state\"]\n"
      "\"predictor.implementation\" = [\"dense\", \"structured\"]\n",
      600);
  const Grid grid = expand_grid(ExperimentDocument::parse_string(more, "more.toml"));
  check_cells(resolve_cells(grid, registry()), seen, "more.toml");
  const Grid none_grid = expand_grid(ExperimentDocument::parse_string(
      experiment(first_order_plant, "plugin = \"none\"\n", pi_controller, setpoint_step), "none.toml"));
  check_cells(resolve_cells(none_grid, registry()), seen, "none.toml");
  // the continuous plants, noisy, with ξ at the input and at the output
  const std::string noise = "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\nts = 1.0\ntheta = 2.5\n";
  const Grid continuous_grid = expand_grid(ExperimentDocument::parse_string(
      experiment("[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\n" + noise, "plugin = \"kfp\"\n",
                 "plugin = \"pid\"\nkp = 0.3\nti = 10.0\n",
                 setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 50\nsize = 0.1\n"
                 "[[grid.plant]]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\n" + noise +
                 "[[grid.plant]]\nplugin = \"sopdt\"\ngain = 1.0\ntau1 = 5.0\ntau2 = 2.0\n" + noise +
                 "[[grid.plant]]\nplugin = \"ipdt\"\ngain = 0.05\ntau = 2.0\n" + noise +
                 "[[grid.plant]]\nplugin = \"tf\"\nnum = [1.0, 1.0]\nden = [4.0, 4.0, 1.0]\n" + noise +
                 "[grid]\n\"plant.disturbance_entry\" = [\"input\", \"output\"]\n"),
      "continuous.toml"));
  check_cells(resolve_cells(continuous_grid, registry()), seen, "continuous.toml");

  for (const auto& entry : registry().entries()) {
    INFO("plugin " << entry->name);
    CHECK(seen.count(entry->name) == 1);
  }
}

TEST_CASE("runs in lanes of controllers with limits give each run alone, bit for bit: saturated, wound up and free") {
  // No shipped experiment limits u. Limits close around the u of the steady
  // state (−0.395) that the noise crosses again and again: the PID's on both
  // sides, on one side only and with a derivative term, the two predictive
  // laws', and a wrong-signed PID held at its limits; every lane saturates,
  // winds up and leaves its limit at samples of its own.
  const std::string noisy = std::string(first_order_plant) + "process_noise_variance = 0.01\nmeasurement_noise_variance = 0.1\n";
  const Grid grid = expand_grid(ExperimentDocument::parse_string(
      experiment(noisy, "plugin = \"kfp\"\n", pi_controller + "td = 2.0\n",
                 setpoint_step +
                     "[[grid.controller]]\nlabel = \"both\"\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\nu_min = -0.45\nu_max = -0.35\n"
                     "[[grid.controller]]\nlabel = \"above\"\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\nu_max = -0.38\n"
                     "[[grid.controller]]\nlabel = \"below\"\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\nu_min = -0.41\n"
                     "[[grid.controller]]\nlabel = \"derivative\"\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\ntd = 2.0\nu_min = -0.45\nu_max = -0.35\n"
                     "[[grid.controller]]\nlabel = \"predictive\"\nplugin = \"predictive\"\nu_min = -0.45\nu_max = -0.35\n"
                     "[[grid.controller]]\nlabel = \"incremental\"\nplugin = \"incremental_predictive\"\nu_min = -0.45\nu_max = -0.35\n"
                     "[[grid.controller]]\nlabel = \"wrong-sign\"\nplugin = \"pid\"\nkp = 1.36\nti = 14.2\nu_min = -0.3\nu_max = 0.3\n",
                 600),
      "limited.toml"));
  std::set<std::string> seen;
  check_cells(resolve_cells(grid, registry()), seen, "limited.toml");
}

TEST_CASE("runs in lanes whose metrics' double sums overflow give each run's metrics alone, bit for bit") {
  // An unstable loop under a divergence bound of 1e300: by sample 800 y is
  // about 1e161, so the sums of e² pass the largest double and the run's
  // metrics need the long double passes over its own trace (metrics.cpp);
  // by 700 it is 1e140, and the double sums hold.
  for (const long samples : {700L, 800L}) {
    INFO(samples << " samples");
    const Experiment e = resolve(experiment(
        "[plant]\nplugin = \"arx\"\na = [-1.6]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n"
        "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n",
        "plugin = \"smith\"\n", pi_controller, setpoint_step, samples));
    Experiment bounded = e;
    bounded.divergence_bound = 1e300;
    const Engine engine(bounded);
    LaneWorkspace lanes;
    check_lanes(engine, 0, lanes);
    const RunResult first = engine.run(engine.run_key(0, 0));
    REQUIRE(first.status.ok());  // so that check_lanes compared the lanes with their runs alone
    const Metrics alone = compute_metrics(first.trace, metrics_window(bounded));
    CHECK(std::isinf(alone.at("ise")) == (samples == 800));
    CHECK(std::isfinite(alone.at("iae")));
  }
}

TEST_CASE("a reused workspace's t and y* columns are its last run's, whichever experiment ran before") {
  // The engine writes t and y* only when the workspace's last run was not
  // one of the same experiment's: here another experiment, with another
  // horizon and set point, runs in between.
  const Experiment a = resolve(experiment(first_order_plant, "plugin = \"smith\"\n", pi_controller, setpoint_step, 300));
  std::string other_step = setpoint_step;
  other_step.replace(other_step.find("at = 10, value = 1.0"), 20, "at = 40, value = -2.0");
  const Experiment b = resolve(experiment(first_order_plant, "plugin = \"smith\"\n", pi_controller, other_step, 280));
  const Engine ea(a), eb(b);
  auto exogenous_hold = [](const Trace& tr, const Experiment& e) {
    const std::vector<double> sp = e.setpoint_trajectory();
    REQUIRE(tr.samples == e.samples);
    for (long k = 0; k < e.samples; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      if (tr.columns[Trace::c_t][i] != double(k) || tr.columns[Trace::c_y_sp][i] != sp[i]) return false;
    }
    return true;
  };
  Workspace ws;
  for (const Engine* engine : {&ea, &ea, &eb, &eb, &ea}) {
    const Experiment& e = engine->experiment();
    INFO("horizon " << e.samples);
    REQUIRE(engine->run_into(engine->run_key(0, 3), ws).ok());
    CHECK(exogenous_hold(ws.trace(), e));
    CHECK(same_bits(ws.trace(), engine->run(engine->run_key(0, 3)).trace));
  }
}

TEST_CASE("the engine builds afresh a plugin that does not restart, and after a failed run") {
  const PluginRegistry reg = PluginRegistry::discover({DELAYLAB_PLUGIN_DIR, DELAYLAB_TEST_PLUGIN_DIR});
  auto resolve_with = [&](long at) {
    ExperimentDocument doc = ExperimentDocument::parse_string(
        experiment(std::string(first_order_plant) + "measurement_noise_variance = 0.1\n", "plugin = \"smith\"\n", pi_controller,
                   setpoint_step + "[[disturbance]]\nplugin = \"test_throw_at\"\nat = " + std::to_string(at) + "\n"),
        "t.toml");
    return doc.resolve(reg);
  };
  const Experiment fine = resolve_with(-1), failing = resolve_with(10);
  const Engine ok(fine), bad(failing);
  Workspace ws;
  REQUIRE(ok.run_into(ok.run_key(0, 0), ws).ok());
  REQUIRE(ok.run_into(ok.run_key(0, 1), ws).ok());  // test_throw_at has no do_restart: built again
  CHECK(same_bits(ws.trace(), ok.run(ok.run_key(0, 1)).trace));
  CHECK_FALSE(bad.run_into(bad.run_key(0, 0), ws).ok());
  REQUIRE(ok.run_into(ok.run_key(0, 2), ws).ok());  // after a failure: everything built again
  CHECK(same_bits(ws.trace(), ok.run(ok.run_key(0, 2)).trace));
}
