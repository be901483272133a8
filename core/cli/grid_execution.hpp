// How `delaylab run` runs a grid's chunks (chunks.hpp): in memory, or into
// the run's result store (result_store.hpp), continuing a killed run's with
// --resume, or only every N-th chunk with --shard K/N; on this process's
// threads, or, in delaylab-mpi, over MPI ranks (set_chunk_executor()).
#pragma once

#include "output_generation.hpp"
#include "result_store.hpp"
#include "runner.hpp"

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace delaylab::cli {

// Runs `chunks` of `plan` and hands each finished one to `on_chunk` (one
// call at a time); returns early once options.stop is set.
using ChunkExecutor = std::function<void(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan,
                                         const std::vector<std::size_t>& chunks, const RunnerOptions& options,
                                         const std::function<void(ChunkResult&&)>& on_chunk)>;
// The executor `run` uses: run_chunks() on this process's threads, unless
// delaylab-mpi installed its own.
const ChunkExecutor& chunk_executor();
void set_chunk_executor(ChunkExecutor executor);

// "K/N" with 0 ≤ K < N; throws ConfigError naming --shard otherwise.
ShardSpec parse_shard(const std::string& text);

// `text` as one word of a POSIX shell: as it is when it needs no quoting,
// else in single quotes ('\'' for a quote inside).
std::string shell_word(const std::string& text);

// The options of `run` that are part of a store's identity or needed to
// prepare the same grid, shell-quoted, each with a space before it: each
// --set, --reduced, --max-runs when not the default, each --plugin-path.
std::string identity_options(const std::vector<std::string>& overrides, bool reduced, long max_runs = 100000,
                             const std::vector<std::filesystem::path>& plugin_path = {});

// The command that continues a stopped run: `delaylab run FILE --resume`,
// then --shard and --out as given, then identity_options().
std::string resume_command(const std::string& file, const std::vector<std::string>& overrides, bool reduced,
                           const std::string& shard, const std::string& out, long max_runs = 100000,
                           const std::vector<std::filesystem::path>& plugin_path = {});

// Where a run keeps its results while it runs.
struct StoreRequest {
  OutputGeneration* generation = nullptr;  // whose staging folder holds the store
  ShardSpec shard;
  StoreOrigin origin;
  std::string resume_command;  // shown when a stopped run can be resumed
  bool resume = false;         // --resume was asked for
};

struct GridExecution {
  std::optional<GridResult> result;  // every chunk's; none for a shard
  std::size_t chunks_run = 0, chunks_resumed = 0, chunks_total = 0;
};

// Runs the grid's chunks: all of them in memory without `store`; else into
// DIR/results.sqlite of the generation's staging folder, first loading what
// a resumed staging folder's store holds (refused, naming the reason, when
// it is another experiment's, tool's or shard's), and only the shard's
// chunks with a shard. SIGINT / SIGTERM: the store is kept for --resume and
// Interrupted is thrown; an executor that throws (a failed MPI rank) also
// leaves the store kept, and what it holds is said before the rethrow.
GridExecution execute_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options,
                           const StoreRequest* store);

}  // namespace delaylab::cli
