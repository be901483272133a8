// The closed loop composed from the plugins' linear realizations
// (closed_loop.hpp) against the engine's own runs: for every configuration of
// the paper's suite that is linear (the time-varying filters in their
// steady-state mode), the noise-free trajectories agree to 1e-9, sample by
// sample, for every signal the engine records. Every linear plugin we ship
// must be covered, and every plugin that is not linear must say why.
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "grid.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

using namespace delaylab;
using namespace delaylab::test;
namespace fs = std::filesystem;

namespace {

std::vector<fs::path> suite_files() {
  std::vector<fs::path> files;
  for (const char* dir : {"experiments/walgama1989", "experiments/examples"})
    for (const auto& f : fs::directory_iterator(fs::path(DELAYLAB_SOURCE_DIR) / dir))
      if (f.path().extension() == ".toml") files.push_back(f.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The cell made noise-free and time-invariant: no plant noise, white
// disturbances and random walks of variance 0, the Kalman filters in their steady-state mode.
Experiment linear_noise_free(const GridCell& cell) {
  ExperimentDocument doc = cell.document();
  const Experiment as_is = doc.resolve(registry());
  doc.set_value("plant.process_noise_variance", 0.0, "test");
  doc.set_value("plant.measurement_noise_variance", 0.0, "test");
  const std::string p = as_is.predictor.entry->name;
  if (p == "kfp" || p == "mkfp") doc.set_value("predictor.mode", std::string("steady-state"), "test");
  for (std::size_t k = 0; k < as_is.disturbances.size(); ++k)
    if (as_is.disturbances[k].entry->name == "white" || as_is.disturbances[k].entry->name == "random_walk")
      doc.set_value("disturbance[" + std::to_string(k) + "].variance", 0.0, "test");
  return doc.resolve(registry());
}

// Largest |a − b| / max(1, |b|) over the samples the engine recorded.
double worst(const std::vector<double>& engine, const Eigen::MatrixXd& z, int col) {
  double w = 0.0;
  for (std::size_t t = 0; t < engine.size(); ++t) {
    const double ref = z(Eigen::Index(t), col);
    w = std::max(w, std::fabs(engine[t] - ref) / std::max(1.0, std::fabs(ref)));
  }
  return w;
}

}  // namespace

TEST_CASE("the composed closed loop reproduces every linear configuration of the suite to 1e-9") {
  std::set<std::string> linear_plugins;
  int configurations = 0;
  for (const auto& file : suite_files()) {
    const Grid grid = expand_grid(ExperimentDocument::parse_file(file));
    for (const auto& cell : grid.cells) {
      const Experiment e = linear_noise_free(cell);
      const Composition comp = compose_closed_loop(e);
      if (!comp.loop) continue;
      ++configurations;
      for (const PluginSpec* s : {&e.plant, &e.predictor, &e.controller}) linear_plugins.insert(s->entry->name);
      for (const auto& d : e.disturbances) linear_plugins.insert(d.entry->name);
      INFO(file.filename().string() << ", cell " << cell.index << " " << cell.coords.dump());
      const RunResult run = test::run(e);
      // an unstable cell (a stability study's) diverges: compared up to where it stopped
      REQUIRE((run.status.ok() || run.status.code == RunStatus::Code::diverged));
      const Eigen::MatrixXd z = deterministic_response(*comp.loop, e);
      CHECK(worst(run.trace.column("y"), z, ClosedLoop::y) < 1e-9);
      CHECK(worst(run.trace.column("y_true"), z, ClosedLoop::y_true) < 1e-9);
      CHECK(worst(run.trace.column("u"), z, ClosedLoop::u) < 1e-9);
      CHECK(worst(run.trace.column("yhat"), z, ClosedLoop::yhat) < 1e-9);
      CHECK(worst(run.trace.column("xi"), z, ClosedLoop::xi) < 1e-9);
      CHECK(worst(run.trace.column("y_sp"), z, ClosedLoop::y_sp) < 1e-9);
    }
  }
  CHECK(configurations > 100);
  // both plants' predictors and controllers of the paper, and the disturbances the suite uses
  for (const char* name : {"arx", "smith", "kfp", "mkfp", "pid", "predictive", "incremental_predictive", "step"})
    CHECK(linear_plugins.count(name) == 1);
}

TEST_CASE("each linear plugin's realization reproduces its own run, signal by signal") {
  // the plugins the suite does not exercise: ramp, sine, white (noise-free), a PID with a filtered derivative,
  // look-ahead set points, second-order models, the continuous plants
  const std::string plant2 = second_order_plant;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {first_order_plant + std::string("[predictor]\nplugin = \"none\"\n"),
       "[controller]\nplugin = \"pid\"\nkp = -0.5\nti = 14.2\ntd = 2.0\nderivative_filter = 5\nlookahead = true\n"},
      {plant2 + "[predictor]\nplugin = \"smith\"\nalpha = 0.4\n",
       "[controller]\nplugin = \"predictive\"\nlookahead = true\n"},
      {plant2 + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.1\n",
       "[controller]\nplugin = \"incremental_predictive\"\nlookahead = true\n"},
      {first_order_plant + std::string("[predictor]\nplugin = \"kfp\"\nrw_over_rv = 1.0\ngamma1 = [0.5]\n"),
       "[controller]\nplugin = \"pid\"\nkp = -1.0\ntd = 1.0\n"},
      // the continuous plants, ξ at the input and at the output, dead times off the sampling grid
      {"[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\n[predictor]\nplugin = \"smith\"\n",
       "[controller]\nplugin = \"pid\"\nkp = 0.5\nti = 10.0\n"},
      {"[plant]\nplugin = \"ipdt\"\ngain = 0.05\ntau = 2.0\ntheta = 4.2\nts = 1.0\n[predictor]\nplugin = \"mkfp\"\n",
       "[controller]\nplugin = \"pid\"\nkp = 2.0\nti = 20.0\n"},
      {"[plant]\nplugin = \"sopdt\"\ngain = 1.0\nzeta = 0.5\nomega_n = 0.3\ntheta = 2.5\nts = 1.0\n"
       "disturbance_entry = \"output\"\ndisturbance_gain = 0.5\n[predictor]\nplugin = \"kfp\"\n",
       "[controller]\nplugin = \"pid\"\nkp = 0.4\nti = 8.0\n"},
      {"[plant]\nplugin = \"tf\"\ngain = 0.5\nnum = [2.0, 1.0]\nden = [6.0, 5.0, 1.0]\ntheta = 1.3\nts = 0.5\n"
       "[predictor]\nplugin = \"none\"\n",
       "[controller]\nplugin = \"pid\"\nkp = 0.5\nti = 10.0\n"},
      // the designed IMC filter under Eq. 31; the filtered Smith predictor on an integrating and an unstable plant
      {plant2 + "[predictor]\nplugin = \"imc\"\nlambda = 0.5\norder = 2\n",
       "[controller]\nplugin = \"predictive\"\nlookahead = true\n"},
      {"[plant]\nplugin = \"ipdt\"\ngain = 0.02\ntheta = 10.0\nts = 1.0\n[predictor]\nplugin = \"filtered_smith\"\n"
       "lambda = 0.5\n",
       "[controller]\nplugin = \"pid\"\nkp = 5.0\nti = 40.0\n"},
      {"[plant]\nplugin = \"fopdt\"\ngain = 1.0\ntau = -10.0\ntheta = 3.0\nts = 1.0\n[predictor]\n"
       "plugin = \"filtered_smith\"\nlambda = 0.3\n",
       "[controller]\nplugin = \"pid\"\nkp = -3.0\nti = 15.0\n"},
  };
  const std::string rest = "[setpoint]\ninitial = 0.5\nsteps = [{ at = 10, value = 1.0 }, { at = 200, value = -1.0 }]\n"
                           "[[disturbance]]\nplugin = \"ramp\"\nat = 50\nslope = 0.01\nduration = 40\n"
                           "[[disturbance]]\nplugin = \"sine\"\nat = 120\namplitude = 0.2\nperiod = 17\nphase = 0.3\n"
                           "[[disturbance]]\nplugin = \"white\"\nvariance = 0.0\nmean = 0.05\n"
                           "[[disturbance]]\nplugin = \"step\"\nat = 250\nsize = -0.3\n";
  std::set<std::string> covered;
  for (const auto& [plant_and_predictor, controller] : cases) {
    const std::string toml = "[experiment]\nname = \"t\"\nsamples = 400\n" + plant_and_predictor + controller + rest;
    INFO(toml);
    const Experiment e = resolve(toml);
    const Composition comp = compose_closed_loop(e);
    REQUIRE(comp.not_linear.empty());
    for (const PluginSpec* s : {&e.plant, &e.predictor, &e.controller}) covered.insert(s->entry->name);
    for (const auto& d : e.disturbances) covered.insert(d.entry->name);
    const RunResult run = test::run(e);
    REQUIRE(run.status.ok());
    const Eigen::MatrixXd z = deterministic_response(*comp.loop, e);
    CHECK(worst(run.trace.column("y"), z, ClosedLoop::y) < 1e-9);
    CHECK(worst(run.trace.column("u"), z, ClosedLoop::u) < 1e-9);
    CHECK(worst(run.trace.column("yhat"), z, ClosedLoop::yhat) < 1e-9);
    CHECK(worst(run.trace.column("xi"), z, ClosedLoop::xi) < 1e-9);
  }
  for (const char* name : {"none", "smith", "imc", "filtered_smith", "kfp", "mkfp", "pid", "predictive",
                           "incremental_predictive", "ramp", "sine", "white", "step", "fopdt", "sopdt", "ipdt", "tf"})
    CHECK(covered.count(name) == 1);
}

TEST_CASE("a plugin that is not linear says why, and the composition names it") {
  const std::string base = first_order_plant;
  struct Case {
    std::string sections, plugin, words;
  };
  const std::vector<Case> cases = {
      {"[predictor]\nplugin = \"kfp\"\nmode = \"time-varying\"\n[controller]\n" + pi_controller, "predictor 'kfp'",
       "time-varying"},
      {"[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller + "u_max = 2.0\n", "controller 'pid'",
       "limited"},
      {"[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller +
           "[[disturbance]]\nplugin = \"random_steps\"\n",
       "disturbance 'random_steps'", "random times"},
  };
  for (const auto& c : cases) {
    const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 100\n" + base + c.sections);
    const Composition comp = compose_closed_loop(e);
    CHECK_FALSE(comp.loop);
    REQUIRE(comp.not_linear.size() == 1);
    CHECK(comp.not_linear[0].find(c.plugin) == 0);
    CHECK(comp.not_linear[0].find(c.words) != std::string::npos);
  }
}
