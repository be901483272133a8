// `delaylab tune` (docs/tuning.md): the setting of a cell's knobs that
// minimises a criterion subject to constraints on other metrics.
//
//   [tune]
//   vary = { "controller.kp" = [-5.0, -0.1],
//            "predictor.rw_over_rv" = { min = 1e-6, max = 1e2, log = true } }
//   minimize = "exact_var_e"              any exact_*, expected_* or Monte Carlo metric
//   subject_to = ["exact_ms <= 1.4"]      metric <= bound, or metric >= bound
//   pareto = "exact_ms"                   optional: the best criterion for each bound
//   pareto_bounds = [1.1, 2.0, 10]        on it: from, to, count
//
// The search, per cell (a grid's cells each on their own): every knob is
// mapped to [0, 1] (log knobs by their logarithm); a coarse grid over that
// box (its corners included) is evaluated; from its best feasible points
// NLopt's COBYLA (derivative-free, with inequality constraints) searches
// locally, to `tolerance` of each knob's range. A candidate whose loop is
// unstable (or whose runs fail) is infeasible, whatever its criterion. When
// no grid point is feasible, COBYLA first minimises the constraints'
// violation; a cell where that ends above zero is infeasible, and the
// result names each constraint still violated and the best value its metric
// reached. Everything is a fixed function of the cell and the spec: no
// random starts, the Monte Carlo criterion from the experiment's own seed
// (common random numbers from one candidate to the next), so the result is
// the same on any number of threads.
#pragma once

#include "config.hpp"
#include "grid.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct TuneKnob {
  std::string path;  // "controller.kp", as --set writes it
  double min = 0.0, max = 1.0;
  bool log = false;  // searched on log10 of the value (min > 0)
  std::string at;    // file:line:column of its entry
  // only in the grid cells whose coordinates match (as [[expect]] `where`
  // matches them; empty: every cell that declares the knob)
  nlohmann::json where = nlohmann::json::object();
};

struct TuneConstraint {
  std::string metric;
  bool upper = true;  // metric <= bound; false: metric >= bound
  double bound = 0.0;
  std::string text;   // "exact_ms <= 1.4"
  std::string at;
};

struct TuneSpec {
  std::vector<TuneKnob> knobs;
  std::string minimize;
  std::vector<TuneConstraint> constraints;
  std::string pareto;                 // a constrained metric's trade-off curve, or empty
  std::vector<double> pareto_bounds;  // the bounds on it, in order
  long grid_points = 0;               // per knob of the starting grid; 0: by the knobs a cell varies (tune_grid_points)
  long starts = 3;                    // local searches, from the best feasible grid points
  double tolerance = 1e-6;            // on each knob, as a fraction of its (log) range
  long max_evaluations = 1000;        // per local search
  long fresh_seeds = 5;               // Monte Carlo criteria: re-evaluations of the optimum with other seeds
  // compare = { axis = "predictor", reference = "PI", along = "plant.theta" }: each
  // cell's criterion as a ratio to the reference choice's in the cell that
  // differs from it in `axis` alone, as a table and a figure over `along`
  std::string compare_axis, compare_reference, compare_along;
  std::string at;                     // the section's file:line:column
  std::string file;                   // the experiment file, for messages
  // what the evaluation needs: exact metrics, expected ones, Monte Carlo runs
  bool needs_expected() const;
  bool needs_runs() const;
};

// [tune] of the document, checked (keys, types, ranges, metric names,
// constraint syntax); nullopt when there is none. Throws ConfigError naming
// file:line:column, the key and what would be valid.
std::optional<TuneSpec> parse_tune(const ExperimentDocument& doc);

// One candidate, as the search saw it.
struct TuneEvaluation {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> values;       // the varied knobs', in their own units
  double criterion = nan;
  double criterion_ci95 = nan;      // Monte Carlo criteria: the 95% half-width over the replicates
  std::vector<double> constrained;  // each constraint's metric
  bool stable = false;              // the loop is stable (linear) or every run finished
  double violation = 0.0;           // Σ of each constraint's violation, relative to its bound; ∞ unstable
  bool feasible() const { return stable && violation == 0.0; }
};

struct TuneParetoPoint {
  double bound = 0.0;
  bool feasible = false;
  TuneEvaluation best;
};

struct TuneResult {
  std::size_t cell = 0;
  nlohmann::json coords = nlohmann::json::object();
  std::vector<std::size_t> knobs;  // the spec's knobs this cell varies (its sections declare them)
  bool feasible = false;
  TuneEvaluation best;               // the optimum, or (infeasible) the candidate of least violation
  std::vector<char> active;          // per constraint: at its bound at the optimum (to 1e-3 relative)
  std::vector<int> at_bound;         // per varied knob: −1 at its lower bound, +1 its upper, 0 inside
  std::vector<TuneEvaluation> history;  // every candidate, in the order evaluated
  std::size_t grid_evaluations = 0;
  std::vector<std::string> searches;    // how each local search ended (NLopt's result)
  std::string infeasible;               // what cannot be met, and the best value reached
  // Monte Carlo criterion: the optimum with the experiment's seed + 1, + 2, …
  std::vector<double> fresh_criteria;
  std::vector<TuneParetoPoint> pareto;
};

// Tunes one cell. Throws ConfigError when a candidate cannot be resolved
// (a knob's range outside what its parameter accepts) or an exact metric is
// asked of a loop that is not linear.
TuneResult tune_cell(const GridCell& cell, const TuneSpec& spec, const PluginRegistry& registry);

// The cell's experiment with its optimum set and without [tune], as TOML
// that `delaylab run` runs as it stands: named `name`, and analysed exactly
// when the criterion is an exact metric.
std::string tuned_toml(const GridCell& cell, const TuneSpec& spec, const TuneResult& result, const std::string& name);

// Whether a knob is a parameter of the cell's experiment: a plugin section's
// key must be its plugin's parameter (a grid over predictors varies
// rw_over_rv in the KFP's cells and alpha in the Smith predictor's); the
// host's sections (experiment, model, metrics, setpoint) have every key they
// accept. nullptr when it applies; else the plugin section that lacks it.
const PluginSpec* tune_knob_applies(const Experiment& e, const std::string& path);
// Whether a cell's coordinates match a knob's `where`.
// Points per knob of a cell's starting grid: grid_points, or 21, 11, 6, 4, 3
// for a cell that varies 1, 2, 3, 4, 5+ knobs.
long tune_grid_points(const TuneSpec& spec, std::size_t knobs);
bool tune_knob_selects(const TuneKnob& knob, const nlohmann::json& coords);

// The result as JSON (tune.json's entry of a cell).
nlohmann::json tune_result_json(const TuneSpec& spec, const TuneResult& result);
nlohmann::json tune_spec_json(const TuneSpec& spec);

}  // namespace delaylab
