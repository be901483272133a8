// `delaylab tune` (core/src/host/tune/tune.hpp) against independent numbers:
// the exact ISE metrics against a long noise-free simulation, and each
// optimum of issue 27 against a fine grid of the exact analysis (the KFP's
// one minimum in Rw/Rv below the 161-point grid's best; the Smith
// predictor's α decided by its bound; the FOPDT PI loop whose load ISE is
// limited by Ms ≤ 1.4, whose unconstrained optimum has Ms > 4, and for which
// Ms ≤ 0.9 is infeasible); and [tune]'s errors, each naming its line.
#include "test_support.hpp"

#include "exact.hpp"
#include "grid.hpp"
#include "metrics.hpp"
#include "tune.hpp"

#include <delaylab/errors.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;
using Catch::Matchers::Contains;

namespace {

const std::string paper_noise =
    "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";

std::string kfp_file(const std::string& tune) {
  return experiment(std::string(first_order_plant) + paper_noise,
                    "plugin = \"kfp\"\nmode = \"steady-state\"\nrw_over_rv = 1.0\n", pi_controller, tune);
}

// FOPDT K = 1, τ = 10 s, θ = 5 s at Ts = 1 s, the load at the process input, PI alone
std::string fopdt_file(const std::string& rest) {
  return "[experiment]\nname = \"f\"\nsamples = 400\nmethod = \"exact\"\n"
         "[plant]\nplugin = \"fopdt\"\ngain = 1.0\ntau = 10.0\ntheta = 5.0\nts = 1.0\ndisturbance_entry = \"input\"\n"
         "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"pid\"\nkp = 1.0\nti = 10.0\n" +
         rest;
}

struct Tuned {
  TuneSpec spec;
  TuneResult result;
};

Tuned tune(const std::string& toml) {
  const ExperimentDocument doc = ExperimentDocument::parse_string(toml, "test.toml");
  const auto spec = parse_tune(doc);
  REQUIRE(spec);
  const Grid grid = expand_grid(doc);
  REQUIRE(grid.cells.size() == 1);
  return {*spec, tune_cell(grid.cells[0], *spec, registry())};
}

double metric(const ExactAnalysis& a, const std::string& name) {
  const auto& names = exact_metric_names();
  const auto values = exact_metric_values(a);
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return values[i];
  FAIL("no metric " << name);
  return 0;
}

ExactAnalysis analyse(const std::string& toml, const std::vector<std::string>& sets) {
  return analyze_exactly(resolve(toml, sets), ExactDepth::exact);
}

std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

const std::string fopdt_knobs =
    "vary = { \"controller.kp\" = [0.05, 5.0], \"controller.ti\" = { min = 1.0, max = 100.0, log = true } }\n"
    "minimize = \"exact_ise_load\"\n";

}  // namespace

TEST_CASE("tune: exact_ise_load and exact_ise_setpoint are the sums of a long noise-free simulation", "[tune]") {
  // the FOPDT loop (load at the process input) and the paper's Smith + PI (load at the output)
  const std::vector<std::string> files = {
      fopdt_file(""),
      experiment(first_order_plant, "plugin = \"smith\"\nalpha = 1.0\n", pi_controller, "", 2000)};
  for (const auto& base : files) {
    const ExactAnalysis a = analyze_exactly(resolve(base), ExactDepth::exact);
    REQUIRE(a.stable);
    // simulated: Σ e² over a horizon long enough for the tail to vanish
    auto simulated = [&](const std::string& rest) {
      const std::string toml = base + rest;
      const Experiment e = resolve(toml, {"experiment.samples=3000", "experiment.method=\"monte-carlo\""});
      return compute_metrics(run(e).trace, metrics_window(e)).at("ise");
    };
    const double load = simulated("[[disturbance]]\nplugin = \"step\"\nat = 0\nsize = 1.0\n");
    const double setpoint = simulated("[setpoint]\nsteps = [{ at = 0, value = 1.0 }]\n");
    INFO(base);
    CHECK(a.ise_load == Approx(load).epsilon(1e-9));
    CHECK(a.ise_setpoint == Approx(setpoint).epsilon(1e-9));
    CHECK(metric(a, "exact_ise_load") == a.ise_load);
    CHECK(metric(a, "exact_ise_setpoint") == a.ise_setpoint);
  }
  // a response with an offset has an infinite ISE: the KFP's load offset (Eq. 26)
  const ExactAnalysis kfp = analyse(kfp_file(""), {});
  REQUIRE(std::fabs(kfp.offset_load) > 0.1);
  CHECK(std::isinf(kfp.ise_load));
  CHECK(std::isfinite(kfp.ise_setpoint));
}

TEST_CASE("tune: the KFP's var(e) has one minimum in Rw/Rv, near 0.0107, below the 161-point grid's best", "[tune]") {
  const Tuned t = tune(kfp_file(
      "[tune]\nvary = { \"predictor.rw_over_rv\" = { min = 1e-6, max = 1e2, log = true } }\nminimize = \"exact_var_e\"\n"));
  REQUIRE(t.result.feasible);
  const double r = t.result.best.values[0], v = t.result.best.criterion;
  CHECK(r == Approx(0.0107).epsilon(0.01));
  CHECK(v < 0.10650701174);
  CHECK(t.result.at_bound[0] == 0);
  // a fine exact grid: 801 points a decade over 1e-6 … 1e2 near the optimum, coarser elsewhere
  std::vector<double> grid;
  for (int i = 0; i <= 160; ++i) grid.push_back(std::pow(10.0, -6.0 + 8.0 * i / 160.0));
  for (int i = 0; i <= 800; ++i) grid.push_back(std::pow(10.0, -2.5 + 1.0 * i / 800.0));
  std::sort(grid.begin(), grid.end());
  std::vector<double> var;
  for (double x : grid) var.push_back(analyse(kfp_file(""), {"predictor.rw_over_rv=" + g17(x)}).variance[0]);
  std::size_t arg = 0, minima = 0;
  for (std::size_t i = 0; i < var.size(); ++i) {
    if (var[i] < var[arg]) arg = i;
    if (i > 0 && i + 1 < var.size() && var[i] < var[i - 1] && var[i] < var[i + 1]) ++minima;
  }
  CHECK(minima == 1);
  // the optimiser is at least as good as the grid, and beside its best point
  CHECK(v <= var[arg] + 1e-12);
  CHECK(r == Approx(grid[arg]).epsilon(0.01));
}

TEST_CASE("tune: the Smith predictor's var(e) rises with α: the search ends at its bound and says so", "[tune]") {
  const std::string base = experiment(std::string(first_order_plant) + paper_noise, "plugin = \"smith\"\nalpha = 1.0\n",
                                      pi_controller);
  const Tuned t = tune(base + "[tune]\nvary = { \"predictor.alpha\" = [0.01, 1.0] }\nminimize = \"exact_var_e\"\n");
  REQUIRE(t.result.feasible);
  CHECK(t.result.best.values[0] == 0.01);
  CHECK(t.result.at_bound == std::vector<int>{-1});
  double last = 0;
  for (int i = 0; i <= 99; ++i) {
    const double alpha = 0.01 + 0.99 * i / 99.0;
    const double v = analyse(base, {"predictor.alpha=" + g17(alpha)}).variance[0];
    INFO("α = " << alpha);
    CHECK(v > last);
    last = v;
    CHECK(t.result.best.criterion <= v + 1e-15);
  }
}

TEST_CASE("tune: FOPDT PI, load ISE under Ms ≤ 1.4: the Ms bound is active, unconstrained Ms > 4, Ms ≤ 0.9 infeasible",
          "[tune]") {
  const Tuned t = tune(fopdt_file("[tune]\n" + fopdt_knobs + "subject_to = [\"exact_ms <= 1.4\"]\n"));
  REQUIRE(t.result.feasible);
  REQUIRE(t.result.active.size() == 1);
  CHECK(t.result.active[0]);
  CHECK(t.result.best.constrained[0] <= 1.4);
  CHECK(t.result.best.constrained[0] == Approx(1.4).epsilon(1e-4));
  CHECK(t.result.at_bound == std::vector<int>{0, 0});
  const double kp = t.result.best.values[0], ti = t.result.best.values[1], ise = t.result.best.criterion;
  // the tuned setting, analysed again on its own
  const ExactAnalysis again = analyse(fopdt_file(""), {"controller.kp=" + g17(kp), "controller.ti=" + g17(ti)});
  CHECK(again.ise_load == Approx(ise).epsilon(1e-12));
  CHECK(again.margins.ms <= 1.4);

  // a fine grid: 61 × 61 over kp and log ti around the optimum; no feasible point is better
  // (to the tolerance the optimiser is asked: 1e-6 of each range), and the grid's
  // best feasible point is beside the optimum
  double grid_best = std::numeric_limits<double>::infinity(), grid_kp = 0, grid_ti = 0;
  double unconstrained = std::numeric_limits<double>::infinity(), unconstrained_ms = 0;
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j) {
      const double k = 0.3 + 2.2 * i / 60.0, T = std::pow(10.0, 0.5 + 1.0 * j / 60.0);
      const ExactAnalysis a = analyse(fopdt_file(""), {"controller.kp=" + g17(k), "controller.ti=" + g17(T)});
      if (!a.stable) continue;
      if (a.ise_load < unconstrained) {
        unconstrained = a.ise_load;
        unconstrained_ms = a.margins.ms;
      }
      if (a.margins.ms <= 1.4 && a.ise_load < grid_best) {
        grid_best = a.ise_load;
        grid_kp = k;
        grid_ti = T;
      }
    }
  CHECK(ise <= grid_best * (1 + 1e-6));
  CHECK(kp == Approx(grid_kp).margin(2.2 / 60.0));
  CHECK(std::log10(ti) == Approx(std::log10(grid_ti)).margin(1.0 / 60.0));
  CHECK(grid_best < ise * 1.01);  // the grid is fine enough to say where the optimum is
  CHECK(unconstrained_ms > 4.0);

  // unconstrained (stability only): the optimum's Ms is above 4, and no grid point beats it
  const Tuned free = tune(fopdt_file("[tune]\n" + fopdt_knobs + "subject_to = [\"exact_ms <= 100\"]\n"));
  REQUIRE(free.result.feasible);
  CHECK(free.result.best.constrained[0] > 4.0);
  CHECK(free.result.best.criterion <= unconstrained * (1 + 1e-6));
  CHECK(free.result.best.criterion < ise);

  // Ms ≤ 0.9: no loop has it; infeasible, naming the constraint and the best reached
  const Tuned bad = tune(fopdt_file("[tune]\n" + fopdt_knobs + "subject_to = [\"exact_ms <= 0.9\"]\n"));
  CHECK_FALSE(bad.result.feasible);
  CHECK_THAT(bad.result.infeasible, Contains("'exact_ms <= 0.9' cannot be met") && Contains("smallest exact_ms"));
  CHECK(bad.result.best.constrained[0] >= 1.0);
}

TEST_CASE("tune: the trade-off curve falls as the Ms bound is relaxed and passes through the constrained optimum",
          "[tune]") {
  const Tuned t = tune(fopdt_file("[tune]\n" + fopdt_knobs +
                                  "subject_to = [\"exact_ms <= 1.4\"]\npareto = \"exact_ms\"\npareto_bounds = [1.2, 1.6, 5]\n"));
  REQUIRE(t.result.pareto.size() == 5);
  for (std::size_t i = 0; i < 5; ++i) {
    INFO(i);
    CHECK(t.result.pareto[i].feasible);
    CHECK(t.result.pareto[i].bound == Approx(1.2 + 0.1 * static_cast<double>(i)));
    CHECK(t.result.pareto[i].best.constrained.back() <= t.result.pareto[i].bound);
    if (i > 0) CHECK(t.result.pareto[i].best.criterion < t.result.pareto[i - 1].best.criterion);
  }
  CHECK(t.result.pareto[2].best.criterion == Approx(t.result.best.criterion).epsilon(1e-6));
}

TEST_CASE("tune: a Monte Carlo criterion is a deterministic function of the knobs (common random numbers)", "[tune]") {
  const std::string toml =
      experiment(std::string(first_order_plant) + paper_noise, "plugin = \"kfp\"\nmode = \"time-varying\"\nrw_over_rv = 1.0\n",
                 pi_controller, "", 400) +
      "[metrics]\nstart = 100\n[tune]\nvary = { \"predictor.rw_over_rv\" = { min = 1e-3, max = 1.0, log = true } }\n"
      "minimize = \"var_e\"\ngrid_points = 7\nstarts = 1\nmax_evaluations = 40\nfresh_seeds = 2\n";
  const std::string with_replicates = std::string(toml).replace(toml.find("samples = 400"), 13, "samples = 400\nreplicates = 20");
  const Tuned a = tune(with_replicates), b = tune(with_replicates);
  REQUIRE(a.result.feasible);
  CHECK(a.result.best.values == b.result.best.values);
  CHECK(a.result.best.criterion == b.result.best.criterion);
  CHECK(std::isfinite(a.result.best.criterion_ci95));
  REQUIRE(a.result.fresh_criteria.size() == 2);
  for (double v : a.result.fresh_criteria) {
    CHECK(v != a.result.best.criterion);  // other streams
    CHECK(v == Approx(a.result.best.criterion).epsilon(0.2));
  }
}

TEST_CASE("tune: [tune] mistakes name the line, the key and what is valid", "[tune]") {
  auto error = [](const std::string& tune_section) -> std::string {
    try {
      (void)parse_tune(ExperimentDocument::parse_string(fopdt_file(tune_section), "test.toml"));
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  CHECK_THAT(error("[tune]\n" + fopdt_knobs + "minimise = 1\n"), Contains("test.toml:") && Contains("tune.minimise") &&
                                                                   Contains("did you mean 'minimize'"));
  CHECK_THAT(error("[tune]\nvary = { \"controller.kp\" = [0.1, 1.0] }\nminimize = \"exact_ise_lod\"\n"),
             Contains("tune.minimize") && Contains("did you mean 'exact_ise_load'"));
  CHECK_THAT(error("[tune]\n" + fopdt_knobs + "subject_to = [\"exact_ms = 1.4\"]\n"),
             Contains("tune.subject_to[0]") && Contains("valid: <=, >="));
  CHECK_THAT(error("[tune]\n" + fopdt_knobs + "subject_to = [\"exact_ms <= x\"]\n"), Contains("no finite number"));
  CHECK_THAT(error("[tune]\nvary = { \"controller.kp\" = [1.0, 0.1] }\nminimize = \"exact_ise_load\"\n"),
             Contains("min must be below max"));
  CHECK_THAT(error("[tune]\nvary = { \"controller.kp\" = { min = 0.0, max = 1.0, log = true } }\nminimize = \"iae\"\n"),
             Contains("a log knob needs min > 0"));
  CHECK_THAT(error("[tune]\nminimize = \"iae\"\n"), Contains("tune.vary") && Contains("expected a table of the knobs"));
  CHECK_THAT(error("[tune]\n" + fopdt_knobs + "pareto = \"exact_gain_margin\"\n"), Contains("pareto_bounds = [from, to, count]"));
  // a candidate the parameter refuses is bad input naming the knob
  const ExperimentDocument doc = ExperimentDocument::parse_string(
      fopdt_file("[tune]\nvary = { \"controller.ti\" = [-5.0, 10.0] }\nminimize = \"exact_ise_load\"\n"), "test.toml");
  const Grid grid = expand_grid(doc);
  CHECK_THROWS_WITH(tune_cell(grid.cells[0], *parse_tune(doc), registry()),
                    Contains("controller.ti = -5") && Contains("cannot be built") && Contains("narrow tune.vary"));
}
