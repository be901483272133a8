// delaylab-mpi: `mpirun -n N delaylab-mpi run EXP [options]` runs a grid's
// chunks (chunks.hpp) on ranks 1 … N−1 and writes the result store and the
// outputs on rank 0, exactly as `delaylab run` does (the same steps, with
// another chunk executor, grid_execution.hpp), so the outputs are
// byte-identical to `delaylab run --jobs 1`. A separate binary, built only
// when CMake finds MPI, so that the plain delaylab needs no MPI at run time.
//
// Rank 0 hands out chunk indices one at a time as ranks finish (cells differ
// in cost, so no fixed split); a rank runs its chunk on TBB (--jobs threads)
// and sends back the encoded ChunkResult. A rank that cannot run (its
// experiment does not load, a chunk throws) reports it, and rank 0 names the
// rank and aborts the job: the store keeps every chunk committed before, and
// `delaylab run --resume` (or delaylab-mpi … --resume) finishes the grid.
#include "commands.hpp"
#include "common.hpp"
#include "grid_execution.hpp"
#include "interrupt.hpp"
#include "run_steps.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <CLI/CLI.hpp>
#include <mpi.h>

#include <chrono>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

namespace {

using namespace delaylab;
using namespace delaylab::cli;

constexpr int tag_work = 1;     // rank 0 → rank: a chunk index, or no_more
constexpr int tag_result = 2;   // rank → rank 0: an encoded ChunkResult
constexpr int tag_failed = 3;   // rank → rank 0: why it cannot run the chunk
constexpr int tag_stopped = 4;  // rank → rank 0: stopped by a signal, the chunk not run
constexpr long long no_more = -1;

void send_work(int rank, long long chunk) { MPI_Send(&chunk, 1, MPI_LONG_LONG, rank, tag_work, MPI_COMM_WORLD); }

// Rank 0's executor: every rank gets a chunk, and another each time it sends one back.
class Distributor {
 public:
  explicit Distributor(int ranks) : ranks_(ranks) {}

  void operator()(const std::vector<ResolvedCell>&, const ChunkPlan&, const std::vector<std::size_t>& chunks,
                  const RunnerOptions& options, const std::function<void(ChunkResult&&)>& on_chunk) {
    released_ = true;
    std::size_t next = 0, outstanding = 0;
    const auto stopped = [&] { return options.stop && options.stop->load(); };
    const auto give = [&](int rank) {
      if (next < chunks.size() && !stopped()) {
        send_work(rank, static_cast<long long>(chunks[next++]));
        ++outstanding;
      } else {
        send_work(rank, no_more);
      }
    };
    for (int r = 1; r < ranks_; ++r) give(r);
    while (outstanding > 0) {
      // Polled with pauses: OpenMPI's blocking probe spins a core, which the
      // ranks' threads need when the ranks share a machine (2 ranks on 2
      // cores ran at half speed); a chunk takes milliseconds, a pause 0.2.
      MPI_Status st;
      for (int arrived = 0;;) {
        MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &arrived, &st);
        if (arrived) break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      int size = 0;
      MPI_Get_count(&st, MPI_CHAR, &size);
      std::string bytes(static_cast<std::size_t>(size), '\0');
      MPI_Recv(bytes.data(), size, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      --outstanding;
      if (st.MPI_TAG == tag_failed) {
        std::cerr << "delaylab-mpi: rank " << st.MPI_SOURCE << " failed: " << bytes
                  << "\n  the chunks committed so far are kept; --resume finishes the grid\n";
        std::cerr.flush();
        MPI_Abort(MPI_COMM_WORLD, 1);
      }
      if (st.MPI_TAG == tag_result) on_chunk(decode_chunk(bytes));
      give(st.MPI_SOURCE);  // a stopped rank gets no_more, as every rank once stop is set
    }
  }

  // Ranks that never got work (rank 0 ended before the grid ran) are told to end.
  void release() {
    if (released_) return;
    released_ = true;
    for (int r = 1; r < ranks_; ++r) send_work(r, no_more);
  }

 private:
  int ranks_;
  bool released_ = false;
};

// Ranks 1 … N−1: the same experiment, prepared quietly; chunks until no_more.
void serve(const RunOptions& opt, const CommonOptions& common) {
  std::optional<PluginRegistry> reg;  // the cells' plugins live in it
  std::optional<PreparedRun> run;
  std::optional<RunnerOptions> options;
  std::optional<ChunkPlan> plan;
  std::string why;
  try {
    reg.emplace(load_registry(common));
    run.emplace(prepare_run(load_document(opt), opt, *reg, false));
    options.emplace(runner_options(*run, opt));
    options->progress = Progress::none;
    plan.emplace(plan_chunks(run->cells, run->base().replicates, *options));
  } catch (const std::exception& e) {
    why = e.what();
  }
  for (;;) {
    long long chunk = no_more;
    MPI_Recv(&chunk, 1, MPI_LONG_LONG, 0, tag_work, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (chunk == no_more) return;
    std::string bytes;
    int tag = tag_result;
    if (!why.empty()) {
      bytes = why, tag = tag_failed;
    } else {
      try {
        std::optional<ChunkResult> r = run_chunk(run->cells, *plan, static_cast<std::size_t>(chunk), *options);
        if (r) bytes = encode_chunk(*r);
        else tag = tag_stopped;
      } catch (const std::exception& e) {
        bytes = "chunk " + std::to_string(chunk) + ": " + e.what(), tag = tag_failed;
      }
    }
    MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_CHAR, 0, tag, MPI_COMM_WORLD);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);  // MPI from the main thread only
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);

  CLI::App app{"delaylab-mpi: delaylab run over MPI ranks (mpirun -n N delaylab-mpi run EXP ...)"};
  app.set_version_flag("--version", std::string("delaylab-mpi ") + version_string);
  app.require_subcommand(1);
  RunOptions opt;
  CommonOptions common;
  auto* run_cmd = app.add_subcommand("run", "run an experiment's grid over the ranks; rank 0 writes the outputs");
  run_cmd->add_option("experiment", opt.file, "experiment file (TOML)")->required();
  run_cmd->add_option("--out", opt.out, "output folder (default: out/<experiment name>)");
  run_cmd->add_option("--set", opt.overrides, "override a parameter: path=value");
  run_cmd->add_option("--jobs,-j", opt.jobs, "threads per rank (default: all cores)");
  run_cmd->add_flag("--quiet,-q", opt.quiet, "no progress output");
  run_cmd->add_flag("--reduced", opt.reduced, "apply the file's [reduced] overrides");
  run_cmd->add_option("--max-runs", opt.max_runs, "refuse grids with more runs than this (default 100000)");
  run_cmd->add_flag("--resume", opt.resume, "continue a killed run from its result store");
  run_cmd->add_option("--plugin-path", common.plugin_path, "extra plugin folder or library (repeatable)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = rank == 0 ? app.exit(e) : e.get_exit_code();  // rank 0 says why
    MPI_Finalize();
    return code == 0 ? exit_ok : exit_bad_input;
  }

  int code = exit_ok;
  if (rank != 0) {
    install_interrupt_handlers();
    serve(opt, common);
  } else if (ranks < 2) {
    std::cerr << "delaylab-mpi: needs at least 2 ranks (rank 0 writes, the others run chunks); "
                 "for one process use delaylab run\n";
    code = exit_bad_input;
  } else {
    install_interrupt_handlers();
    Distributor distributor(ranks);
    set_chunk_executor([&distributor](const std::vector<ResolvedCell>& cells, const ChunkPlan& plan,
                                      const std::vector<std::size_t>& chunks, const RunnerOptions& options,
                                      const std::function<void(ChunkResult&&)>& on_chunk) {
      distributor(cells, plan, chunks, options, on_chunk);
    });
    try {
      code = command_run(opt, common);
    } catch (const Interrupted& e) {
      std::cerr << "delaylab-mpi: " << e.what() << '\n';
      code = e.exit_code();
    } catch (const Error& e) {
      std::cerr << "delaylab-mpi: error: " << e.what() << '\n';
      code = exit_bad_input;
    } catch (const std::exception& e) {
      std::cerr << "delaylab-mpi: internal error: " << e.what() << '\n';
      code = exit_run_failed;
    }
    distributor.release();
  }
  MPI_Finalize();
  return code;
}
