// The grid runner: every (cell × replicate) run on TBB, reproducibly.
//
// Each run's stream comes from Engine::run_key(cell, replicate), and each
// result is stored at index cell·R + replicate, so every output is the same
// for any --jobs and any scheduling. A run that fails is recorded with its
// message; the others finish. Runs are grouped in chunks (chunks.hpp), the
// unit a store commits and a rank runs; a cell's aggregates are combined from
// its chunks' in chunk order, so they too are the same for any --jobs, shard
// or rank. Traces are kept only for runs `keep_trace` selects: in the chunk's
// result, and handed to `on_trace` from the worker.
#pragma once

#include "chunks.hpp"
#include "engine.hpp"
#include "grid.hpp"
#include "metrics.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct ExactAnalysis;

struct ResolvedCell {
  const GridCell* cell = nullptr;
  std::unique_ptr<Experiment> experiment;  // stable address for the engine
  std::unique_ptr<Engine> engine;  // null for a cell analysed instead of simulated
  std::shared_ptr<const ExactAnalysis> exact;  // exact.hpp: analyse_cells(); null until then
};

// Resolves every cell before anything runs; errors name the grid axis.
// Without `engines`, build_engines() builds them once the cells that are
// analysed instead of simulated are known (an engine holds its set point:
// 16 KB a cell of 2000 samples, 160 MB for a 10 000-point exact curve).
std::vector<ResolvedCell> resolve_cells(const Grid& grid, const PluginRegistry& registry, bool engines = true);
// An engine for each cell that has none and is not skipped (skip[c] non-zero).
void build_engines(std::vector<ResolvedCell>& cells, const std::vector<char>& skip);
// Frees the cells and the grid's cells in parallel: a 10 000-cell grid is
// millions of small blocks, a quarter of a second for one thread to free.
void free_cells(std::vector<ResolvedCell>& cells, Grid& grid);

enum class Progress { none, bar, lines };

struct RunnerOptions {
  unsigned jobs = 0;  // 0: every core
  // Replicates of a cell run lane_width at a time (Engine::run_lanes), every
  // number bit for bit as when each runs alone (false: each alone).
  bool lanes = true;
  Progress progress = Progress::none;
  std::function<bool(std::size_t cell, long replicate)> keep_trace;
  std::function<void(std::size_t cell, long replicate, const Trace&)> on_trace;  // called from workers
  // Once set (SIGINT, SIGTERM), no new run starts; the grid's result is then incomplete.
  const std::atomic<bool>* stop = nullptr;
  std::vector<char> skip_cells;  // non-zero: the cell is not simulated (its runs are 'not_run')
  // Keep every run's record (cells.csv has a row per run); without, only
  // per-cell aggregates and the first failure of each cell (keep_runs()).
  bool keep_runs = true;
  std::size_t chunk_runs = 0;  // runs per chunk; 0: chunk_runs(samples of the first cell)
};

struct GridResult {
  std::vector<RunRecord> runs;  // index cell·R + replicate; empty without keep_runs
  long replicates = 1;
  double seconds = 0.0;
  std::size_t chunk_runs = 0;  // of the chunks the totals were combined from (0: unknown)
  // Per cell, combined from its chunks in chunk order; empty: derive from `runs`.
  std::vector<GridAccumulator::CellTotal> totals;
  // Failed runs in run order: all of them with keep_runs, else the first of each cell.
  std::vector<RunRecord> failed;
  std::map<std::pair<std::size_t, long>, Trace> traces;  // the runs keep_trace selected
  std::size_t failures() const;
  // `totals`, or the same computed from `runs` in chunks of chunk_runs.
  std::vector<GridAccumulator::CellTotal> cell_totals(std::size_t cells) const;
  // `failed`, or the failed runs of `runs`.
  std::vector<RunRecord> failed_runs() const;
};

// Whether a grid keeps every run's record: [experiment] keep_runs, or by
// default up to keep_runs_limit runs (a record is about 130 bytes in memory,
// and cells.csv has a line of about 160 bytes per run).
inline constexpr std::uint64_t keep_runs_limit = 1000000;
bool keep_runs(const Experiment& experiment, std::uint64_t runs) noexcept;

// The plan of a grid's chunks (chunk_runs from `options`, or from the first cell's samples).
ChunkPlan plan_chunks(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options);

// Runs the given chunks (in parallel, and each chunk's runs in parallel) and
// hands each finished chunk to `on_chunk`, from a worker thread, one call at
// a time. Once `options.stop` is set no new run starts, and a chunk that did
// not finish is not handed on.
void run_chunks(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, const std::vector<std::size_t>& chunks,
                const RunnerOptions& options, const std::function<void(ChunkResult&&)>& on_chunk);

// One chunk, its runs on `options.jobs` threads; nullopt when stopped.
std::optional<ChunkResult> run_chunk(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, std::size_t chunk,
                                     const RunnerOptions& options);

// Every run of the grid, in memory.
GridResult run_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options);
// The result of a grid whose chunks an accumulator has all received.
GridResult grid_result(GridAccumulator&& accumulator);

// Mean, sample standard deviation, 95% confidence half-width (Student t) and
// count of the finite values of one metric over a cell's successful runs,
// from the cell's moments combined over its chunks (chunks.hpp).
struct Aggregate {
  double mean = 0, std = 0, ci95 = 0;
  std::size_t n = 0;
};
std::vector<std::map<std::string, Aggregate>> aggregate(const GridResult& result, std::size_t cells);

// t quantile 0.975 for `dof` degrees of freedom.
double student_t975(std::size_t dof);

}  // namespace delaylab
