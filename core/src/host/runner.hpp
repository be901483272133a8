// The grid runner: every (cell × replicate) run on TBB, reproducibly.
//
// Each run's stream comes from Engine::run_key(cell, replicate), and each
// result is stored at index cell·R + replicate, so every output is the same
// for any --jobs and any scheduling. A run that fails is recorded with its
// message; the others finish. Traces are kept only for runs `keep_trace`
// selects, handed to `on_trace` from the worker (stream them to disk there).
#pragma once

#include "engine.hpp"
#include "grid.hpp"
#include "metrics.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace delaylab {

struct ExactAnalysis;

struct ResolvedCell {
  const GridCell* cell = nullptr;
  std::unique_ptr<Experiment> experiment;  // stable address for the engine
  std::unique_ptr<Engine> engine;
  std::shared_ptr<const ExactAnalysis> exact;  // exact.hpp: analyse_cells(); null until then
};

// Resolves every cell before anything runs; errors name the grid axis.
std::vector<ResolvedCell> resolve_cells(const Grid& grid, const PluginRegistry& registry);

struct RunRecord {
  std::size_t cell = 0;
  long replicate = 0;
  std::uint64_t key = 0;
  RunStatus status;
  Metrics metrics;
};

enum class Progress { none, bar, lines };

struct RunnerOptions {
  unsigned jobs = 0;  // 0: every core
  Progress progress = Progress::none;
  std::function<bool(std::size_t cell, long replicate)> keep_trace;
  std::function<void(std::size_t cell, long replicate, const Trace&)> on_trace;  // called from workers
  // Once set (SIGINT, SIGTERM), no new run starts; the grid's result is then incomplete.
  const std::atomic<bool>* stop = nullptr;
  std::vector<char> skip_cells;  // non-zero: the cell is not simulated (its runs are 'not_run')
};

struct GridResult {
  std::vector<RunRecord> runs;  // index cell·R + replicate
  long replicates = 1;
  double seconds = 0.0;
  std::size_t failures() const;
};

GridResult run_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options);

// Mean, sample standard deviation, 95% confidence half-width (Student t) and
// count of the finite values of one metric over a cell's successful runs.
struct Aggregate {
  double mean = 0, std = 0, ci95 = 0;
  std::size_t n = 0;
};
std::vector<std::map<std::string, Aggregate>> aggregate(const GridResult& result, std::size_t cells);

// t quantile 0.975 for `dof` degrees of freedom.
double student_t975(std::size_t dof);

}  // namespace delaylab
