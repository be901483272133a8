// Expectations: claims on metrics, checked after a grid runs (a CI gate).
//
//   [[expect]]
//   name  = "kfp-beats-sp"                       short id
//   claim = "the KFP's minimum var_e is below the SP's for every α"
//   left  = { where = { predictor = "KFP" }, metric = "var_e", reduce = "min" }
//   op    = "<"                                  <, <=, >, >=, ==, != (== and != use `tolerance`)
//   right = { where = { predictor = "SP" }, metric = "var_e", reduce = "each" }
//   # or: value = 1e-3
//
//   [[expect]]                                   a trend along an axis
//   kind  = "monotonic"
//   left  = { where = { predictor = "SP" }, metric = "var_du" }
//   along = "predictor.alpha"
//   trend = "increasing"                         or "decreasing"
//
// A side selects the cells whose coordinates match `where` (a list value
// matches any of its elements: { predictor = ["SP", "KFP"] }; a list-valued
// axis matches a list whole: { "model.a" = [-0.9] }), takes each one's
// mean of `metric` (|mean| with abs = true, times `factor`) and reduces them: "single" (the
// default: exactly one cell), "min", "max", "mean", or "each" (the claim must
// hold for every one; two "each" sides pair cells by their other coordinates).
//
//   [[expect]]                                   a property of the predictor's analysis
//   kind = "analysis"                            (`delaylab analyze --json`, Eqs. 14-15)
//   where = { predictor = "KFP" }                every matching cell's predictor
//   quantity = "/multiplications_all/time-varying/dense/multiplications"   a JSON pointer
//   op = "==" value = 208
//
//   [[expect]]                                   the exact analysis's verdict (exact.hpp)
//   kind = "stable"                              or "unstable": every matching cell's loop;
//   where = { "predictor.rw_over_rv" = 0.01 }    a cell that is not linear fails it
//
// Metrics: those of metrics.hpp, and with [experiment] method = "exact" or
// "both" the exact ones (exact_var_e, …, exact.hpp), with "both" also the
// expected values (expected_var_e, …).
//
// `deviation = "why"` marks a claim of the paper that our faithful reading
// does not reproduce: it is checked and reported, but does not fail the run.
#pragma once

#include "config.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct Selector {
  nlohmann::json where = nlohmann::json::object();
  std::string metric;
  std::string reduce = "single";
  bool abs = false;
  double factor = 1.0;  // the side's values are multiplied by it ("left < 0.5 × right")
};

struct Expectation {
  std::string name, claim, kind = "compare", op, along, trend, deviation, quantity;
  nlohmann::json where = nlohmann::json::object();  // kind = "analysis"
  Selector left;
  std::optional<Selector> right;
  std::optional<double> value;
  double tolerance = 0.0;
  std::string at;  // file:line:column
  std::string path;  // "expect[0]"
};

struct ExpectationResult {
  bool pass = false;
  std::string detail;  // the values behind the verdict, in words
  nlohmann::json json;
};

// Parses and checks the [[expect]] entries against the grid (every selector
// must match a cell); throws ConfigError with file:line.
std::vector<Expectation> parse_expectations(const ExperimentDocument& doc, const Grid& grid);

// The claims, checked against the resolved cells before anything runs: each
// analysis claim's matching cells' predictors have an analysis
// (analyze_predictor()) with a number at `quantity`, and no side asks a
// Monte Carlo metric of a cell that method = "exact" analyses instead of
// simulating (it has none). Throws ConfigError at the claim's file:line.
void check_analysis_expectations(const std::vector<Expectation>& expectations, const Grid& grid,
                                 const std::vector<ResolvedCell>& cells);

std::vector<ExpectationResult> evaluate_expectations(const std::vector<Expectation>& expectations, const Grid& grid,
                                                     const std::vector<std::map<std::string, Aggregate>>& aggregates,
                                                     const std::vector<ResolvedCell>& cells);

// The metric names an expectation may use: metric_names(), then exact_metric_names().
const std::vector<std::string>& expectation_metrics();

// Cells whose coordinates match `where` (numbers compared to 1e-12 relative;
// a list matches any of its elements).
std::vector<std::size_t> select_cells(const Grid& grid, const nlohmann::json& where);

}  // namespace delaylab
