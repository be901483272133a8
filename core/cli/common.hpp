// Shared steps of the subcommands: loading plugins and experiment documents,
// and the one checking path of `validate` and `run`.
#pragma once

#include "commands.hpp"

#include "config.hpp"
#include "expect.hpp"
#include "grid.hpp"
#include "loader.hpp"
#include "plots.hpp"
#include "runner.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <utility>
#include <vector>

namespace delaylab::cli {

PluginRegistry load_registry(const CommonOptions& common);

// What `delaylab describe NAME` prints, and its --json (plugins_cmd.cpp).
std::string describe_text(const PluginEntry& e);
nlohmann::json describe_json(const PluginEntry& e);
ExperimentDocument load_document(const RunOptions& opt);

// The context experiment check-plugin resolves a plugin in (check_plugin_cmd.cpp):
// the paper's first-order plant and design model, the Smith predictor and the
// paper's PI, with `tested` in its kind's place (its parameters not set), and
// the section that place is ("plant", "predictor", "controller", "disturbance[0]").
ExperimentDocument plugin_context_document(const PluginEntry& tested, long samples);
std::string plugin_context_section(PluginKind kind);

// An experiment checked as far as it can be without running it.
struct CheckedExperiment {
  ExperimentDocument document;
  Grid grid;
  std::vector<ResolvedCell> cells;  // point into `grid`: move the whole, never copy parts
  std::vector<Expectation> expectations;
  std::vector<PlotSpec> plots;
  std::vector<std::pair<std::size_t, long>> plotted;  // the (cell, replicate) traces the plots draw
  // cells analysed exactly instead of simulated: linear under method = "exact",
  // and not drawn by a timeseries plot (a trace needs a run)
  std::vector<char> analysed;
  std::size_t runs = 0;                                // cells × replicates
  double exact_seconds = 0;                            // analyze_cells() (exact_cells.hpp), which fills cells[c].exact
  const Experiment& base() const { return *cells.front().experiment; }
};

// Everything `run` checks before it starts, in this order, and all that
// `validate` does: the file (a regular text file of sane size), --set and
// [reduced]; the grid's size from its axes' lengths against --max-runs (in
// checked arithmetic, before a cell is built); the memory the run would need
// (sizes.hpp) before the cells are resolved, and again before the runs with
// what resolving told; every cell, expectation and plot, and each cell's
// exact analysis (which refuses a linear realization that does not fit).
// Throws an Error naming the file, line and parameter (or the flag, or the
// plugin) and what is valid.
CheckedExperiment check_experiment(const RunOptions& opt, const PluginRegistry& registry);
// The same from a document already read and --set (the fuzzer's entry,
// tests/fuzz): [reduced] if opt.reduced, and everything after.
CheckedExperiment check_document(ExperimentDocument doc, const RunOptions& opt, const PluginRegistry& registry);

}  // namespace delaylab::cli
