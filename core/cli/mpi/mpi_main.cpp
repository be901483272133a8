// delaylab-mpi: `mpirun -n N delaylab-mpi run EXP [options]` runs a grid's
// chunks (chunks.hpp) on all N ranks and writes the result store and the
// outputs on rank 0, exactly as `delaylab run` does (the same options,
// options.hpp, and the same steps with another chunk executor,
// grid_execution.hpp), so the outputs are byte-identical to
// `delaylab run --jobs 1`. A separate binary, built only when CMake finds
// MPI, so that the plain delaylab needs no MPI at run time.
//
// One dispenser hands out chunk indices in index order as they are asked for
// (cells differ in cost, so no fixed split): to a worker thread of rank 0's
// and to ranks 1 … N−1, each of which holds one chunk in reserve so that it
// never waits for rank 0 between two chunks. A chunk runs on TBB (--jobs
// threads a rank). Rank 0's main thread alone calls MPI (MPI_THREAD_FUNNELED)
// and commits every chunk to the store, its worker's and the other ranks',
// one at a time; the accumulator combines them in chunk order.
//
// A rank that cannot run (its experiment does not load, is not rank 0's, or a
// chunk throws) reports it; rank 0 hands out no more chunks, commits those
// still in flight, names the rank and exits 1: the store keeps every chunk
// that finished, and `delaylab run --resume` (or delaylab-mpi … --resume)
// finishes the grid. A rank that crashes is named by mpirun.
#include "commands.hpp"
#include "common.hpp"
#include "grid_execution.hpp"
#include "interrupt.hpp"
#include "options.hpp"
#include "run_steps.hpp"

#include "result_store.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <CLI/CLI.hpp>
#include <mpi.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <iostream>
#include <list>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

namespace {

// One message, one write: mpirun forwards a rank's stderr in the pieces it was
// written in, and may print its MPI_ABORT notice between two of them.
void say(const std::string& message) { std::cerr << message + "\n" << std::flush; }

using namespace delaylab;
using namespace delaylab::cli;

constexpr int tag_identity = 1;  // rank 0 → rank: the grid's identity (result_store.hpp), before any chunk
constexpr int tag_work = 2;      // rank 0 → rank: a chunk index, or no_more
constexpr int tag_result = 3;    // rank → rank 0: an encoded ChunkResult
constexpr int tag_failed = 4;    // rank → rank 0: why it cannot run the chunk
constexpr int tag_stopped = 5;   // rank → rank 0: stopped by a signal, the chunk not run
constexpr long long no_more = -1;
// Chunks a rank holds: the one it runs and the next, so that it goes on while rank 0 answers.
constexpr int held_per_rank = 2;
// A waiting thread probes at this interval instead of in OpenMPI's blocking
// calls, which spin a core that the ranks' threads need when ranks share a
// machine (2 ranks on 2 cores ran at half speed). No rank waits for rank 0
// between chunks (each holds the next), so the interval costs no compute.
constexpr auto probe_pause = std::chrono::milliseconds(1);

// A rank could not run its chunk (rank 0's message names it): exit 1, like a failed run.
class RankFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void send_work(int rank, long long chunk) { MPI_Send(&chunk, 1, MPI_LONG_LONG, rank, tag_work, MPI_COMM_WORLD); }

// Waits for a request to complete, probing with pauses (see probe_pause).
void await(MPI_Request& request) {
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(probe_pause);
  }
}

// Rank 0's executor: its own worker thread and the other ranks take chunks from one dispenser.
class Distributor {
 public:
  explicit Distributor(int ranks) : ranks_(ranks), held_(static_cast<std::size_t>(ranks), 0), ended_(static_cast<std::size_t>(ranks), 0) {}

  void operator()(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, const std::vector<std::size_t>& chunks,
                  const RunnerOptions& options, const std::function<void(ChunkResult&&)>& on_chunk) {
    used_ = true;
    chunks_ = &chunks;
    options_ = &options;
    const std::string identity = identity_of(cells, plan, options.keep_runs).hash;
    for (int r = 1; r < ranks_; ++r)
      MPI_Send(identity.data(), static_cast<int>(identity.size()), MPI_CHAR, r, tag_identity, MPI_COMM_WORLD);
    for (int r = 1; r < ranks_; ++r) give(r);

    std::thread worker([&] { work(cells, plan, options); });
    try {
      collect(on_chunk);
    } catch (...) {
      halt();
      worker.join();
      throw;  // ranks may still hold chunks: main() aborts the job (clean() is false)
    }
    worker.join();
    if (!failure_.empty()) {
      say("delaylab-mpi: " + failure_);
      throw RankFailed(failure_);
    }
  }

  // Ranks that never got work (rank 0 ended before the grid ran) are told to end.
  void release() {
    if (used_) return;
    used_ = true;
    for (int r = 1; r < ranks_; ++r) send_work(r, no_more);
  }

  // Whether every rank was told to end with nothing in flight (else the job is aborted).
  bool clean() const {
    for (int r = 1; r < ranks_; ++r)
      if (!ended_[std::size_t(r)] || held_[std::size_t(r)] > 0) return false;
    return true;
  }

 private:
  // The next chunk to run, in index order; none once all are out, stopped or a rank failed.
  std::optional<std::size_t> take() {
    std::lock_guard<std::mutex> lock(m_);
    if (halted_ || (options_->stop && options_->stop->load()) || next_ >= chunks_->size()) return std::nullopt;
    return (*chunks_)[next_++];
  }
  void halt() {
    std::lock_guard<std::mutex> lock(m_);
    halted_ = true;
  }
  void fail(const std::string& why) {
    if (!failure_.empty()) return;  // the first one is named
    failure_ = why;
    halt();
  }

  // Chunks not yet handed out.
  std::size_t left() {
    std::lock_guard<std::mutex> lock(m_);
    return chunks_->size() - next_;
  }

  // Tops up rank r's chunks; a rank that gets no more is told so, once. Near
  // the end a rank holds one chunk only: one held in reserve there would keep
  // another rank idle for a chunk's time.
  void give(int r) {
    const auto i = static_cast<std::size_t>(r);
    while (!ended_[i] && held_[i] < (left() > static_cast<std::size_t>(ranks_) ? held_per_rank : 1)) {
      if (const auto k = take()) {
        send_work(r, static_cast<long long>(*k));
        ++held_[i];
      } else {
        send_work(r, no_more);
        ended_[i] = 1;
      }
    }
  }

  // Rank 0's worker thread: chunks from the dispenser, run here, queued for the main thread.
  void work(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, const RunnerOptions& options) {
    std::size_t current = 0;
    std::string error;
    try {
      while (const auto k = take()) {
        current = *k;
        std::optional<ChunkResult> r = run_chunk(cells, plan, current, options);
        if (!r) break;  // stopped
        std::lock_guard<std::mutex> lock(m_);
        done_.push_back(std::move(*r));
        ready_.notify_one();
      }
    } catch (const std::exception& e) {
      error = "rank 0 failed: chunk " + std::to_string(current) + ": " + e.what();
    } catch (...) {
      error = "rank 0 failed: chunk " + std::to_string(current) + ": an exception that is not a std::exception";
    }
    std::lock_guard<std::mutex> lock(m_);
    worker_error_ = error;
    worker_finished_ = true;
    ready_.notify_one();
  }

  // The main thread: commits what the worker and the ranks finish until both are done.
  void collect(const std::function<void(ChunkResult&&)>& on_chunk) {
    struct Incoming {  // a message being received; a list keeps its buffer in place
      int source = 0, tag = 0;
      std::string bytes;
      MPI_Request request = MPI_REQUEST_NULL;
    };
    std::list<Incoming> incoming;
    for (;;) {
      bool progressed = false;
      std::deque<ChunkResult> mine;
      bool finished = false;
      std::string worker_error;
      {
        std::lock_guard<std::mutex> lock(m_);
        mine.swap(done_);
        finished = worker_finished_;
        worker_error.swap(worker_error_);
      }
      if (!worker_error.empty()) fail(worker_error);
      for (ChunkResult& c : mine) on_chunk(std::move(c));
      progressed = !mine.empty();

      // received without blocking: a large result may need its sender's progress, and the
      // sender is running its next chunk
      for (int arrived = 1;;) {
        MPI_Message message;
        MPI_Status st;
        MPI_Improbe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &arrived, &message, &st);
        if (!arrived) break;
        int size = 0;
        MPI_Get_count(&st, MPI_CHAR, &size);
        Incoming& in = incoming.emplace_back();
        in.source = st.MPI_SOURCE;
        in.tag = st.MPI_TAG;
        in.bytes.resize(static_cast<std::size_t>(size));
        MPI_Imrecv(in.bytes.data(), size, MPI_CHAR, &message, &in.request);
      }
      for (auto it = incoming.begin(); it != incoming.end();) {
        int complete = 0;
        MPI_Test(&it->request, &complete, MPI_STATUS_IGNORE);
        if (!complete) {
          ++it;
          continue;
        }
        --held_[std::size_t(it->source)];
        if (it->tag == tag_result) on_chunk(decode_chunk(it->bytes));
        else if (it->tag == tag_failed) fail("rank " + std::to_string(it->source) + " failed: " + it->bytes);
        give(it->source);  // a stopped rank, as every rank once stop is set or a rank failed, gets no_more
        it = incoming.erase(it);
        progressed = true;
      }

      bool ranks_busy = false;
      for (int r = 1; r < ranks_; ++r) ranks_busy = ranks_busy || held_[std::size_t(r)] > 0;
      if (finished && mine.empty() && !ranks_busy) return;
      if (progressed) continue;
      std::unique_lock<std::mutex> lock(m_);
      // the worker's chunks wake this thread at once; the ranks' are probed for
      if (ranks_busy) ready_.wait_for(lock, probe_pause, [&] { return !done_.empty() || worker_finished_ != finished; });
      else ready_.wait(lock, [&] { return !done_.empty() || worker_finished_; });
    }
  }

  int ranks_;
  std::vector<int> held_;     // per rank: chunks sent and not yet answered
  std::vector<char> ended_;   // per rank: told no_more
  bool used_ = false;
  std::string failure_;       // the first rank that failed, and why
  const std::vector<std::size_t>* chunks_ = nullptr;
  const RunnerOptions* options_ = nullptr;
  // shared with the worker thread:
  std::mutex m_;
  std::condition_variable ready_;
  std::size_t next_ = 0;      // the dispenser: chunks_[next_] is the next to run
  bool halted_ = false;
  std::deque<ChunkResult> done_;  // the worker's chunks, for the main thread to commit
  bool worker_finished_ = false;
  std::string worker_error_;
};

// Ranks 1 … N−1: the same experiment, prepared quietly; chunks until no_more.
void serve(const RunOptions& opt, const CommonOptions& common) {
  std::optional<PluginRegistry> reg;  // the cells' plugins live in it
  std::optional<PreparedRun> run;
  std::optional<RunnerOptions> options;
  std::optional<ChunkPlan> plan;
  std::string why, identity;
  try {
    reg.emplace(load_registry(common));
    run.emplace(prepare_run(load_document(opt), opt, *reg, false));
    options.emplace(runner_options(*run, opt));
    options->progress = Progress::none;
    plan.emplace(plan_chunks(run->cells, run->base().replicates, *options));
    identity = identity_of(run->cells, *plan, options->keep_runs).hash;
  } catch (const std::exception& e) {
    why = e.what();
  }
  std::string sending;  // the last result, until rank 0 has received it
  MPI_Request sent = MPI_REQUEST_NULL;
  for (;;) {
    MPI_Status st;
    for (int arrived = 0; !arrived;) {
      MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &arrived, &st);
      if (!arrived) std::this_thread::sleep_for(probe_pause);
    }
    if (st.MPI_TAG == tag_identity) {
      int size = 0;
      MPI_Get_count(&st, MPI_CHAR, &size);
      std::string theirs(static_cast<std::size_t>(size), '\0');
      MPI_Recv(theirs.data(), size, MPI_CHAR, 0, tag_identity, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (why.empty() && theirs != identity)
        why = "it prepared another grid than rank 0 (its identity is " + identity + ", rank 0's " + theirs +
              "): the experiment file, a --set, --reduced or the plugins differ between the ranks";
      continue;
    }
    long long chunk = no_more;
    MPI_Recv(&chunk, 1, MPI_LONG_LONG, 0, tag_work, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (chunk == no_more) break;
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
      } catch (...) {
        bytes = "chunk " + std::to_string(chunk) + ": an exception that is not a std::exception", tag = tag_failed;
      }
    }
    await(sent);  // the previous result is out: its buffer can be reused
    sending = std::move(bytes);
    MPI_Isend(sending.data(), static_cast<int>(sending.size()), MPI_CHAR, 0, tag, MPI_COMM_WORLD, &sent);
  }
  await(sent);
}

// --jobs' default on a rank: the machine's cores shared by its ranks, within
// the cores this rank may use (mpirun binds ranks to cores by default). Each
// rank's TBB would otherwise take every core: N ranks on one machine would
// run N threads a core.
unsigned default_jobs() {
  MPI_Comm here;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &here);
  int ranks_here = 1;
  MPI_Comm_size(here, &ranks_here);
  MPI_Comm_free(&here);
  const unsigned machine = std::max(1u, std::thread::hardware_concurrency());
  cpu_set_t set;
  CPU_ZERO(&set);
  const unsigned mine = sched_getaffinity(0, sizeof set, &set) == 0 ? static_cast<unsigned>(CPU_COUNT(&set)) : machine;
  return std::clamp(machine / static_cast<unsigned>(std::max(1, ranks_here)), 1u, std::max(1u, mine));
}

// The end of the job for every rank: MPI_Finalize waits for the others
// spinning, which would take a core from rank 0 while it writes the outputs.
void finish_together() {
  MPI_Request request;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  await(request);
  MPI_Finalize();
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);  // MPI from the main thread only
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);

  CLI::App app{"delaylab-mpi: delaylab run over MPI ranks (mpirun -n N delaylab-mpi run EXP ...)", "delaylab-mpi"};
  app.set_version_flag("--version", std::string("delaylab-mpi ") + version_string);
  app.require_subcommand(1);
  RunOptions opt;
  CommonOptions common;
  add_run_command(app, "run an experiment's grid over the ranks; rank 0 writes the store and the outputs",
                  "threads a rank (default: the machine's cores shared by its ranks)", opt, common);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = rank == 0 ? app.exit(e) : e.get_exit_code();  // rank 0 says why
    MPI_Finalize();
    return code == 0 ? exit_ok : exit_bad_input;
  }
  const unsigned jobs = default_jobs();  // collective: every rank asks
  if (opt.jobs == 0) opt.jobs = jobs;

  install_interrupt_handlers();
  if (rank != 0) {
    serve(opt, common);
    finish_together();
    return exit_ok;
  }
  int code = exit_ok;
  Distributor distributor(ranks);
  set_chunk_executor([&distributor](const std::vector<ResolvedCell>& cells, const ChunkPlan& plan,
                                    const std::vector<std::size_t>& chunks, const RunnerOptions& options,
                                    const std::function<void(ChunkResult&&)>& on_chunk) {
    distributor(cells, plan, chunks, options, on_chunk);
  });
  try {
    code = command_run(opt, common);
  } catch (const RankFailed&) {  // named when it happened
    code = exit_run_failed;
  } catch (const Interrupted& e) {
    say(std::string("delaylab-mpi: ") + e.what());
    code = e.exit_code();
  } catch (const Error& e) {
    say(std::string("delaylab-mpi: error: ") + e.what());
    code = exit_bad_input;
  } catch (const std::exception& e) {
    say(std::string("delaylab-mpi: internal error: ") + e.what());
    code = exit_run_failed;
  }
  distributor.release();
  if (!distributor.clean()) {  // ranks still hold chunks that nobody will receive
    std::cerr.flush();
    MPI_Abort(MPI_COMM_WORLD, code);
  }
  finish_together();
  return code;
}
