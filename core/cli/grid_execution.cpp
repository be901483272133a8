#include "grid_execution.hpp"

#include "commands.hpp"
#include "interrupt.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <iostream>

namespace delaylab::cli {

namespace fs = std::filesystem;

std::string shell_word(const std::string& text) {
  const bool plain = !text.empty() && std::all_of(text.begin(), text.end(), [](unsigned char c) {
    return std::isalnum(c) || std::strchr("_./=:,+-@%^", c) != nullptr;
  });
  if (plain) return text;
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string identity_options(const std::vector<std::string>& overrides, bool reduced, long max_runs,
                             const std::vector<std::filesystem::path>& plugin_path) {
  std::string c;
  for (const auto& s : overrides) c += " --set " + shell_word(s);
  if (reduced) c += " --reduced";
  if (max_runs != RunOptions{}.max_runs) c += " --max-runs " + std::to_string(max_runs);
  for (const auto& p : plugin_path) c += " --plugin-path " + shell_word(p.string());
  return c;
}

std::string resume_command(const std::string& file, const std::vector<std::string>& overrides, bool reduced,
                           const std::string& shard, const std::string& out, long max_runs,
                           const std::vector<std::filesystem::path>& plugin_path) {
  std::string c = "delaylab run " + shell_word(file) + " --resume";
  if (!shard.empty()) c += " --shard " + shell_word(shard);
  if (!out.empty()) c += " --out " + shell_word(out);
  return c + identity_options(overrides, reduced, max_runs, plugin_path);
}

namespace {

ChunkExecutor& executor_slot() {
  static ChunkExecutor executor = [](const std::vector<ResolvedCell>& cells, const ChunkPlan& plan,
                                     const std::vector<std::size_t>& chunks, const RunnerOptions& options,
                                     const std::function<void(ChunkResult&&)>& on_chunk) {
    run_chunks(cells, plan, chunks, options, on_chunk);
  };
  return executor;
}

// A resumed staging folder keeps its store only: outputs (and temporaries)
// that a run killed while writing them left are written again.
void clear_all_but_store(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name == store_file_name || name == std::string(store_file_name) + "-wal" ||
        name == std::string(store_file_name) + "-shm")
      continue;
    fs::remove_all(e.path(), ec);
    if (ec) throw ConfigError(e.path().string() + ": cannot remove what a killed run left: " + ec.message());
  }
}

}  // namespace

const ChunkExecutor& chunk_executor() { return executor_slot(); }
void set_chunk_executor(ChunkExecutor executor) { executor_slot() = std::move(executor); }

ShardSpec parse_shard(const std::string& text) {
  const auto bad = [&](const std::string& why) {
    return ConfigError("--shard " + text + ": " + why + "; write K/N for shard K of N, 0 ≤ K < N (e.g. --shard 0/16)");
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw bad("no '/'");
  const auto number = [&](const std::string& s, const char* what) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
      throw bad(std::string(what) + " is not a whole number below 10^9");
    return static_cast<std::size_t>(std::stoul(s));
  };
  ShardSpec s;
  s.index = number(text.substr(0, slash), "K");
  s.count = number(text.substr(slash + 1), "N");
  if (s.count == 0) throw bad("N is 0");
  if (s.index >= s.count) throw bad("K is not below N");
  return s;
}

GridExecution execute_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options,
                           const StoreRequest* request) {
  const auto t0 = std::chrono::steady_clock::now();
  const ChunkPlan plan = plan_chunks(cells, replicates, options);
  GridExecution out;
  out.chunks_total = plan.count();
  const bool shard = request && request->shard.count > 1;
  std::vector<std::size_t> todo =
      shard ? plan.shard(request->shard.index, request->shard.count) : plan.shard(0, 1);
  const std::size_t ours = todo.size();  // the chunks this run (or shard) is for
  // a shard holds only its chunks: nothing to combine here (delaylab merge does)
  std::optional<GridAccumulator> acc;
  if (!shard) acc.emplace(plan, options.keep_runs);

  std::optional<ResultStore> store;
  if (request) {
    OutputGeneration& generation = *request->generation;
    const fs::path file = generation.staging() / store_file_name;
    const StoreIdentity identity = identity_of(cells, plan, options.keep_runs);
    const std::string kept = (generation.staging().parent_path().filename() / generation.staging().filename()).string();
    const bool blank = generation.resumed() && ResultStore::holds_nothing(file);
    if (blank) {
      // killed as it created the store: no work done, the whole grid runs
      std::error_code ec;
      for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(file.string() + suffix, ec);
      std::cerr << "delaylab: --resume: " << kept << " holds an empty result store; running the whole grid\n";
    }
    if (generation.resumed() && fs::exists(fs::symlink_status(file))) {
      generation.keep_staging();  // a store that cannot be resumed stays as it was
      ResultStore old = ResultStore::open(file, true);
      std::string why = old.mismatch(identity);
      if (why.empty() && old.shard().count != request->shard.count)
        why = "it holds shard " + old.shard().str() + ", and this run is " +
              (shard ? "shard " + request->shard.str() : std::string("the whole grid"));
      else if (why.empty() && old.shard().index != request->shard.index)
        why = "it holds shard " + old.shard().str() + ", and this run is shard " + request->shard.str();
      if (!why.empty()) {
        // the options the store was made with, which a command that continues it gives again
        const StoreOrigin& made = old.origin();
        throw ConfigError(generation.target().string() + ": cannot resume from " + file.string() + ": " + why +
                          "; it was made by `delaylab run " + shell_word(made.experiment_file) +
                          identity_options(made.overrides, made.reduced) +
                          "`: give the same options with --resume to continue it, or run without --resume to start "
                          "afresh (that discards the store)");
      }
      clear_all_but_store(generation.staging());
      if (acc) old.load(*acc);
      const std::vector<std::size_t> have = old.chunks();
      std::vector<char> done(plan.count(), 0);
      for (const std::size_t k : have) done[k] = 1;
      std::erase_if(todo, [&](std::size_t k) { return done[k] != 0; });
      out.chunks_resumed = have.size();
      store.emplace(std::move(old));
      if (options.progress != Progress::none)
        std::cerr << "delaylab: resuming from " << file.string() << ": " << have.size() << " chunk(s) done, "
                  << todo.size() << " to run\n";
    } else {
      if (generation.resumed()) {
        clear_all_but_store(generation.staging());
        if (!blank) std::cerr << "delaylab: --resume: " << kept << " holds no result store; running the whole grid\n";
      } else if (request->resume) {
        std::cerr << "delaylab: --resume: no unfinished run to continue in " << kept << "; running the whole grid\n";
      }
      // A plain run's store is for a run that was stopped or killed: it need not wait for the disk
      // (two to three syncs, 3-7 ms of W1's time here). A shard's, and a run's that --resume was
      // asked for, also survive a power cut (result_store.hpp).
      const StoreDurability durability =
          request->resume || request->shard.count > 1 ? StoreDurability::power_cut : StoreDurability::process_kill;
      store.emplace(ResultStore::create(file, identity, request->origin, request->shard, durability));
      generation.keep_staging();  // from now on, what is done is kept for --resume
    }
  }

  std::size_t committed = 0;
  // what a stopped or failed grid leaves for --resume
  const auto tell_kept = [&] {
    if (store)
      std::cerr << "delaylab: " << out.chunks_resumed + committed << " of " << ours << " chunk(s) are kept in "
                << store->file().string() << "; "
                << (request->resume_command.empty() ? std::string("--resume") : request->resume_command)
                << " finishes the grid\n";
  };
  try {
    chunk_executor()(cells, plan, todo, options, [&](ChunkResult&& chunk) {
      if (store) store->commit(chunk);
      ++committed;
      if (acc) acc->add(std::move(chunk));
    });
  } catch (...) {  // a chunk or an MPI rank failed: what was committed stays
    tell_kept();
    throw;
  }
  out.chunks_run = committed;
  if (interrupt_flag().load()) {
    tell_kept();
    throw_if_interrupted();
  }
  if (committed < todo.size())
    throw Error("the grid ended with " + std::to_string(committed) + " of " + std::to_string(todo.size()) + " chunk(s) run");
  if (acc) {
    out.result = grid_result(std::move(*acc));
    out.result->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return out;
}

}  // namespace delaylab::cli
