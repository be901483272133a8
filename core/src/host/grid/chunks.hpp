// Chunks: the fixed decomposition of a grid's runs that every way of running
// it shares (one process, a result store and --resume, shards, MPI ranks).
//
// Run i (i = cell·R + replicate, 0 ≤ i < cells·R) belongs to chunk
// i / chunk_runs; chunk_runs depends on the experiment alone (chunk_runs()),
// never on --jobs, shards or ranks. A chunk is the unit that is committed to
// a store, handed to a shard or a rank, and aggregated: each chunk's runs are
// folded in run order into a partial aggregate per cell (count, mean, M2;
// Welford), and a cell's partials are combined in chunk-index order (Chan,
// Golub and LeVeque's pairwise update), so that the floating-point result is
// the same whichever thread, process or machine ran which chunk, and in
// whichever order the chunks arrived (GridAccumulator).
#pragma once

#include "engine.hpp"
#include "metrics.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace delaylab {

// One run's outcome, at index cell·R + replicate.
struct RunRecord {
  std::size_t cell = 0;
  long replicate = 0;
  std::uint64_t key = 0;
  RunStatus status;
  Metrics metrics;
};

// Count, mean and sum of squared deviations of the values of one metric
// over some runs of one cell, NaN (undefined) left out. A run's ±∞ (its sums
// overflowed) makes the mean that ∞ and the spread ∞: an overflow never
// drops out of a cell's mean and leaves it small.
struct Moments {
  std::uint64_t n = 0;
  double mean = 0.0, m2 = 0.0;
  void add(double x) noexcept;                   // Welford's update
  static Moments combine(const Moments& a, const Moments& b) noexcept;  // a's runs before b's
};

// What a chunk contributes to one cell: its runs, failures and moments.
struct CellPartial {
  std::size_t cell = 0;
  std::uint64_t runs = 0, failed = 0;
  std::array<Moments, Metrics::count> metrics{};
};

// The outcome of one chunk, as a store keeps it and a rank sends it.
struct ChunkResult {
  std::size_t index = 0;
  std::vector<CellPartial> cells;  // the cells its runs belong to, in order
  std::vector<RunRecord> runs;     // every run with keep_runs; else only the first failed run of each cell
  std::vector<std::pair<std::pair<std::size_t, long>, Trace>> traces;  // the runs a plot or trace.csv shows
  double seconds = 0.0;            // time spent running it
};

// A chunk's result as bytes and back (what an MPI rank sends rank 0):
// native byte order, doubles bit for bit, so that the receiver combines the
// same numbers the sender computed.
std::string encode_chunk(const ChunkResult& chunk);
// Throws Error when `bytes` is not a whole encoded chunk.
ChunkResult decode_chunk(const std::string& bytes);

class ChunkPlan {
 public:
  ChunkPlan() = default;
  ChunkPlan(std::size_t cells, long replicates, std::size_t chunk_runs);
  std::size_t cells() const noexcept { return cells_; }
  long replicates() const noexcept { return replicates_; }
  std::size_t chunk_runs() const noexcept { return chunk_runs_; }
  std::uint64_t total_runs() const noexcept { return total_; }
  std::size_t count() const noexcept { return count_; }
  // [first, last) run indices of chunk k.
  std::pair<std::uint64_t, std::uint64_t> range(std::size_t k) const noexcept;
  // The chunks that shard `k` of `n` runs: every n-th, from k (k < n).
  std::vector<std::size_t> shard(std::size_t k, std::size_t n) const;

 private:
  std::size_t cells_ = 0, chunk_runs_ = 1, count_ = 0;
  long replicates_ = 1;
  std::uint64_t total_ = 0;
};

// Runs per chunk for runs of `samples` samples: about 10^6 samples a chunk
// (a few milliseconds of work), between 1 and 1024 runs.
std::size_t chunk_runs(long samples) noexcept;

// Folds runs [first, first + records.size()) of a chunk, in order, into its
// per-cell partials. Runs not ok, and values that are not finite, are not
// counted in the moments (a failed run has no metrics).
std::vector<CellPartial> fold_runs(const std::vector<RunRecord>& records);

// Per-cell totals of a whole grid: chunks are added in any order and
// combined in chunk-index order as soon as every earlier chunk is in, so
// that only the chunks that arrived early are held.
class GridAccumulator {
 public:
  struct CellTotal {
    std::uint64_t runs = 0, failed = 0;
    std::array<Moments, Metrics::count> metrics{};
  };

  GridAccumulator(const ChunkPlan& plan, bool keep_runs);
  // Throws Error when the chunk was added before (a duplicated shard).
  void add(ChunkResult chunk);
  bool has(std::size_t chunk) const noexcept { return chunk < done_.size() && done_[chunk]; }
  std::size_t chunks_done() const noexcept { return added_; }
  bool complete() const noexcept { return added_ == plan_.count(); }

  // Valid once complete():
  const std::vector<CellTotal>& totals() const noexcept { return totals_; }
  // Every run with keep_runs (index cell·R + replicate), else empty.
  std::vector<RunRecord>& runs() noexcept { return runs_; }
  // Failed runs in run order: all of them with keep_runs, else the first of each cell.
  const std::vector<RunRecord>& failures() const noexcept { return failures_; }
  std::map<std::pair<std::size_t, long>, Trace>& traces() noexcept { return traces_; }
  double seconds() const noexcept { return seconds_; }
  const ChunkPlan& plan() const noexcept { return plan_; }
  bool keep_runs() const noexcept { return keep_runs_; }

 private:
  void fold(const ChunkResult& chunk);
  ChunkPlan plan_;
  bool keep_runs_;
  std::vector<char> done_;
  std::size_t added_ = 0, next_ = 0;     // next_: the first chunk not yet combined
  std::map<std::size_t, ChunkResult> early_;
  std::vector<CellTotal> totals_;
  std::vector<RunRecord> runs_, failures_;
  std::vector<char> failure_seen_;       // without keep_runs: a cell's first failure is in failures_
  std::map<std::pair<std::size_t, long>, Trace> traces_;
  double seconds_ = 0.0;
};

}  // namespace delaylab
