// The steps of `delaylab run`, shared with `merge` (which rebuilds the
// experiment from a store and writes the outputs from its results) and with
// delaylab-mpi's ranks (which prepare the same experiment and run chunks).
#pragma once

#include "commands.hpp"

#include "config.hpp"
#include "expect.hpp"
#include "grid.hpp"
#include "output_generation.hpp"
#include "plots.hpp"
#include "runner.hpp"

#include <chrono>
#include <filesystem>
#include <utility>
#include <vector>

namespace delaylab::cli {

// An experiment checked, resolved and analysed exactly, ready to run.
struct PreparedRun {
  ExperimentDocument document;
  Grid grid;
  std::vector<ResolvedCell> cells;  // point into grid
  std::vector<Expectation> expectations;
  std::vector<PlotSpec> plots;
  std::vector<std::pair<std::size_t, long>> plotted;  // the traces the plots show
  double exact_seconds = 0.0;
  std::vector<char> skip;  // cells analysed exactly, not simulated
  std::size_t exact_cells = 0, unstable = 0, hidden_unstable = 0, not_linear = 0;
  std::size_t runs = 0;    // simulated runs
  bool keep_runs = true;
  std::chrono::steady_clock::time_point started;  // when the command began, for "… in all"
  const Experiment& base() const { return *cells.front().experiment; }
};

// Parses opt.file with its overrides (load_document()), then prepare_run().
PreparedRun prepare_run(const RunOptions& opt, const PluginRegistry& registry);
// Everything validate checks (check_document(), common.hpp: --reduced, the
// limits and --max-runs, every cell, expectation and plot, and each cell's
// exact analysis), then counts what the analysis found. `notes`: print what
// the analysis found (unstable and non-linear cells) to stderr.
PreparedRun prepare_run(ExperimentDocument document, const RunOptions& opt, const PluginRegistry& registry,
                        bool notes = true);

// The runner's options for this run, the same on every rank.
RunnerOptions runner_options(const PreparedRun& run, const RunOptions& opt);

// Writes cells.csv, summary.json, the traces, the plots and index.html into
// `dir` and commits `generation` (if any); prints the summary lines.
RunOutcome write_run_outputs(const PreparedRun& run, const RunOptions& opt, const PluginRegistry& registry,
                             const GridResult& result, const std::filesystem::path& dir,
                             const std::filesystem::path& shown, OutputGeneration* generation);

}  // namespace delaylab::cli
