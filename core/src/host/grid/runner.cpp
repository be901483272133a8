#include "runner.hpp"
#include "parallel.hpp"

#include "human.hpp"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <algorithm>
#include <limits>
#include <mutex>
#include <thread>

namespace delaylab {

std::vector<ResolvedCell> resolve_cells(const Grid& grid, const PluginRegistry& registry, bool engines) {
  // in parallel (each cell builds its plugins once to check them); the
  // error reported is the first cell's, whatever the scheduling
  std::vector<ResolvedCell> out(grid.cells.size());
  std::vector<std::exception_ptr> errors(grid.cells.size());
  parallel_for_each(std::size_t{0}, grid.cells.size(), [&](std::size_t i) {
    try {
      ResolvedCell& r = out[i];
      r.cell = &grid.cells[i];
      r.experiment = std::make_unique<Experiment>(grid.cells[i].document().resolve(registry));
      if (engines) r.engine = std::make_unique<Engine>(*r.experiment);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (!errors[i]) continue;
    if (grid.cells.size() < 2) std::rethrow_exception(errors[i]);
    try {  // a grid's: say which of its cells, since the message speaks of the base sections and their keys
      std::rethrow_exception(errors[i]);
    } catch (const ConfigError& e) {
      throw ConfigError(std::string(e.what()) + " (in grid cell " + std::to_string(i) + " of " +
                        std::to_string(grid.cells.size()) + ", " +
                        grid.cells[i].coords.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + ")");
    }
  }
  return out;
}

void free_cells(std::vector<ResolvedCell>& cells, Grid& grid) {
  parallel_for_each(std::size_t{0}, std::max(cells.size(), grid.cells.size()), [&](std::size_t c) {
    // moved out, and so destroyed, on this thread
    if (c < cells.size()) { const ResolvedCell gone = std::move(cells[c]); }
    if (c < grid.cells.size()) { const GridCell gone = std::move(grid.cells[c]); }
  });
  cells.clear();
  grid.cells.clear();
}

void build_engines(std::vector<ResolvedCell>& cells, const std::vector<char>& skip) {
  parallel_for_each(std::size_t{0}, cells.size(), [&](std::size_t c) {
    if (!cells[c].engine && !(c < skip.size() && skip[c])) cells[c].engine = std::make_unique<Engine>(*cells[c].experiment);
  });
}

std::size_t GridResult::failures() const {
  std::size_t n = 0;
  if (!totals.empty()) {
    for (const auto& t : totals) n += static_cast<std::size_t>(t.failed);
    return n;
  }
  for (const auto& r : runs) n += r.status.failed();
  return n;
}

std::vector<GridAccumulator::CellTotal> GridResult::cell_totals(std::size_t cells) const {
  if (!totals.empty()) return totals;
  // the same folds as a grid's chunks: one definition of the aggregates
  const ChunkPlan plan(cells, replicates, chunk_runs ? chunk_runs : 1024);
  GridAccumulator acc(plan, false);
  for (std::size_t k = 0; k < plan.count(); ++k) {
    const auto [first, last] = plan.range(k);
    ChunkResult chunk;
    chunk.index = k;
    chunk.cells = fold_runs(std::vector<RunRecord>(runs.begin() + static_cast<std::ptrdiff_t>(first),
                                                   runs.begin() + static_cast<std::ptrdiff_t>(last)));
    acc.add(std::move(chunk));
  }
  return acc.totals();
}

std::vector<RunRecord> GridResult::failed_runs() const {
  if (!totals.empty()) return failed;
  std::vector<RunRecord> out;
  for (const auto& r : runs)
    if (r.status.failed()) out.push_back(r);
  return out;
}

namespace {
// The calling thread's workspace, kept from grid to grid and freed by that
// thread alone: when a later run rebuilds its plugins, or at thread exit.
// A workspace made per grid is freed by the thread that ends the grid, and
// glibc keeps what it frees in that thread's cache: the worker's old
// memory then holds the next grid's plugins of the other thread, beside the
// worker's own, and two threads write one cache line every sample (on two
// threads the grid did 0.80–0.87 of twice one thread's runs, 0.95 without).
Workspace& thread_workspace() {
  thread_local Workspace ws;
  return ws;
}
LaneWorkspace& thread_lane_workspace() {
  thread_local LaneWorkspace ws;
  return ws;
}

void print_progress(Progress mode, std::size_t done, std::size_t total, double elapsed) {
  const double rate = elapsed > 0 ? double(done) / elapsed : 0.0;
  const double eta = rate > 0 ? double(total - done) / rate : 0.0;
  if (mode == Progress::bar) {
    const int width = 30;
    const int filled = total ? int(double(width) * double(done) / double(total)) : width;
    std::fprintf(stderr, "\r  [%.*s%*s] %zu/%zu runs  %.0f runs/s  ETA %s ", filled,
                 "##############################", width - filled, "", done, total, rate, format_duration(eta).c_str());
    if (done == total) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "  %zu/%zu runs done (%.0f runs/s, %s left)\n", done, total, rate,
                 done == total ? "nothing" : format_duration(eta).c_str());
  }
  std::fflush(stderr);
}

unsigned jobs_of(const RunnerOptions& opt) {
  return opt.jobs ? opt.jobs : static_cast<unsigned>(tbb::info::default_concurrency());
}

// Runs done, counted by each thread on a cache line of its own, summed by
// the progress display: both threads adding to one counter after every
// microseconds-long run cost the grid 2–3% of its parallel efficiency, and
// batching the additions needed a clock read per run.
struct alignas(64) Count {
  std::atomic<std::size_t> runs{0};
};

// One chunk's runs, in parallel within the current arena: isolated, so that
// a thread waiting for this chunk's runs takes no other chunk meanwhile.
std::optional<ChunkResult> execute_chunk(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, std::size_t k,
                                         const RunnerOptions& opt, std::vector<Count>* done) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t R = static_cast<std::size_t>(plan.replicates());
  // not a structured binding: the lambda below captures `first`, which clang 14 refuses of a binding
  const std::uint64_t first = plan.range(k).first, last = plan.range(k).second;
  std::vector<RunRecord> records(static_cast<std::size_t>(last - first));
  std::atomic<bool> stopped{false};
  std::mutex traces_mutex;
  ChunkResult out;
  out.index = k;
  // What the threads share out: a group of lane_width replicates of one cell
  // (run in lanes), or one run (a cell's last replicates, a cell analysed
  // exactly, or lanes off): items [begin, begin + count) of `records`.
  struct Item {
    std::size_t begin, count;
  };
  std::vector<Item> items;
  items.reserve(records.size());
  for (std::size_t j = 0; j < records.size();) {
    const std::size_t c = (static_cast<std::size_t>(first) + j) / R;
    std::size_t same = 1;  // runs from j on in cell c
    while (j + same < records.size() && (static_cast<std::size_t>(first) + j + same) / R == c) ++same;
    const bool simulated = opt.skip_cells.empty() || !opt.skip_cells[c];
    const std::size_t group = opt.lanes && simulated ? lane_width : 1;
    for (; same >= group; same -= group, j += group) items.push_back({j, group});
    for (; same > 0; --same, ++j) items.push_back({j, 1});
  }
  tbb::this_task_arena::isolate([&] {
    parallel_for_ranges(tbb::blocked_range<std::size_t>(0, items.size()), [&](const tbb::blocked_range<std::size_t>& range) {
      Workspace& ws = thread_workspace();  // reused from run to run
      std::atomic<std::size_t>* counted =
          done ? &(*done)[static_cast<std::size_t>(tbb::this_task_arena::current_thread_index())].runs : nullptr;
      // A run's record from its metrics, and its trace if it is wanted
      // (`trace()` gives it: a run in lanes has one only when asked).
      const auto record = [&](RunRecord& rec, const Metrics& metrics, const auto& trace) {
        rec.metrics = metrics;
        if (opt.keep_trace && opt.keep_trace(rec.cell, rec.replicate)) {
          const Trace& tr = trace();
          if (opt.on_trace) opt.on_trace(rec.cell, rec.replicate, tr);
          std::lock_guard<std::mutex> lock(traces_mutex);
          out.traces.push_back({{rec.cell, rec.replicate}, tr});
        }
        // runs simulated, as the progress total counts them (a cell analysed exactly has none)
        if (counted) counted->store(counted->load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // one writer
      };
      // a cell whose lanes failed here runs its other groups alone: its runs
      // diverge or fail, and each group would be run twice
      std::size_t failed_in_lanes = std::numeric_limits<std::size_t>::max();
      for (std::size_t it = range.begin(); it != range.end(); ++it) {
        if (opt.stop && opt.stop->load(std::memory_order_relaxed)) {
          stopped.store(true, std::memory_order_relaxed);
          return;
        }
        const Item item = items[it];
        for (std::size_t j = item.begin; j < item.begin + item.count; ++j) {
          const std::size_t i = static_cast<std::size_t>(first) + j;
          RunRecord& rec = records[j];
          rec.cell = i / R;
          rec.replicate = static_cast<long>(i % R);
          rec.key = run_key(*cells[rec.cell].experiment, rec.cell, static_cast<std::uint64_t>(rec.replicate));
        }
        const std::size_t c = records[item.begin].cell;
        if (!opt.skip_cells.empty() && opt.skip_cells[c]) {  // analysed exactly instead
          records[item.begin].status.code = RunStatus::Code::not_run;
          continue;
        }
        const Engine& engine = *cells[c].engine;
        if (item.count == lane_width && c != failed_in_lanes) {
          LaneWorkspace& lanes = thread_lane_workspace();
          std::array<std::uint64_t, lane_width> keys;
          for (std::size_t k = 0; k < lane_width; ++k) keys[k] = records[item.begin + k].key;
          if (engine.run_lanes(keys, lanes)) {
            const std::array<Metrics, lane_width> metrics = compute_metrics(lanes, metrics_window(engine.experiment()));
            for (std::size_t k = 0; k < lane_width; ++k)
              record(records[item.begin + k], metrics[k], [&]() -> const Trace& { return lanes.trace(k); });
            continue;
          }
          // a lane failed: each run alone says what happened, and where
          failed_in_lanes = c;
        }
        for (std::size_t j = item.begin; j < item.begin + item.count; ++j) {
          static const Trace no_trace;
          records[j].status = engine.run_into(records[j].key, ws);
          // a failed run has no metrics, NaN, not those of the part that ran
          const Metrics metrics =
              compute_metrics(records[j].status.ok() ? ws.trace() : no_trace, metrics_window(engine.experiment()));
          record(records[j], metrics, [&]() -> const Trace& { return ws.trace(); });
        }
      }
    });
  });
  if (stopped.load()) return std::nullopt;
  std::sort(out.traces.begin(), out.traces.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  out.cells = fold_runs(records);
  if (opt.keep_runs) {
    out.runs = std::move(records);
  } else {  // the first failed run of each cell
    for (const RunRecord& r : records)
      if (r.status.failed() && (out.runs.empty() || out.runs.back().cell != r.cell)) out.runs.push_back(r);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}
}  // namespace

bool keep_runs(const Experiment& e, std::uint64_t runs) noexcept { return e.keep_runs.value_or(runs <= keep_runs_limit); }

ChunkPlan plan_chunks(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& options) {
  const std::size_t per = options.chunk_runs ? options.chunk_runs
                                             : chunk_runs(cells.empty() ? 1 : cells.front().experiment->samples);
  return ChunkPlan(cells.size(), replicates, per);
}

std::optional<ChunkResult> run_chunk(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, std::size_t chunk,
                                     const RunnerOptions& opt) {
  tbb::task_arena arena(static_cast<int>(jobs_of(opt)));
  std::optional<ChunkResult> out;
  arena.execute([&] { out = execute_chunk(cells, plan, chunk, opt, nullptr); });
  return out;
}

void run_chunks(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, const std::vector<std::size_t>& chunks,
                const RunnerOptions& opt, const std::function<void(ChunkResult&&)>& on_chunk) {
  const auto t0 = std::chrono::steady_clock::now();
  const unsigned jobs = jobs_of(opt);
  // the runs to simulate: the runs of cells analysed exactly are not run,
  // and a progress line that counted them would contradict the result's count
  std::size_t total = 0;
  const auto R = static_cast<std::size_t>(plan.replicates());
  for (const std::size_t k : chunks)
    for (auto i = static_cast<std::size_t>(plan.range(k).first); i < static_cast<std::size_t>(plan.range(k).second); ++i)
      total += opt.skip_cells.empty() || !opt.skip_cells[i / R];
  std::vector<Count> done(jobs);
  const auto runs_done = [&done] {
    std::size_t n = 0;
    for (const auto& c : done) n += c.runs.load(std::memory_order_relaxed);
    return n;
  };
  std::mutex sink;  // on_chunk is called one at a time
  auto work = [&] {
    parallel_for_ranges(tbb::blocked_range<std::size_t>(0, chunks.size(), 1), [&](const tbb::blocked_range<std::size_t>& range) {
      for (std::size_t j = range.begin(); j != range.end(); ++j) {
        if (opt.stop && opt.stop->load(std::memory_order_relaxed)) return;
        std::optional<ChunkResult> r = execute_chunk(cells, plan, chunks[j], opt, &done);
        if (!r) return;
        std::lock_guard<std::mutex> lock(sink);
        on_chunk(std::move(*r));
      }
    });
  };

  tbb::task_arena arena(static_cast<int>(jobs));
  if (opt.progress == Progress::none || total == 0) {
    arena.execute(work);
    return;
  }
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  std::exception_ptr error;
  std::thread worker([&] {
    try {
      arena.execute(work);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(m);
    finished = true;
    cv.notify_all();
  });
  const auto period = opt.progress == Progress::bar ? std::chrono::milliseconds(200) : std::chrono::seconds(5);
  std::unique_lock<std::mutex> lock(m);
  while (!cv.wait_for(lock, period, [&] { return finished; })) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    print_progress(opt.progress, runs_done(), total, el);
  }
  lock.unlock();
  worker.join();
  if (error) std::rethrow_exception(error);
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print_progress(opt.progress, runs_done(), total, el);
}

GridResult grid_result(GridAccumulator&& acc) {
  GridResult result;
  result.replicates = acc.plan().replicates();
  result.chunk_runs = acc.plan().chunk_runs();
  result.totals = acc.totals();
  result.failed = acc.failures();
  result.runs = std::move(acc.runs());
  result.traces = std::move(acc.traces());
  return result;
}

GridResult run_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const ChunkPlan plan = plan_chunks(cells, replicates, opt);
  GridAccumulator acc(plan, opt.keep_runs);
  std::vector<std::size_t> all(plan.count());
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
  run_chunks(cells, plan, all, opt, [&](ChunkResult&& c) { acc.add(std::move(c)); });
  const bool complete = acc.complete();
  GridResult result = grid_result(std::move(acc));
  if (!complete) result.totals.clear();  // stopped: the runs that ran, and no totals that would look complete
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

double student_t975(std::size_t dof) {
  static const double table[] = {0,     12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                 2.201, 2.179,  2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080,
                                 2.074, 2.069,  2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof == 0) return std::numeric_limits<double>::quiet_NaN();
  if (dof <= 30) return table[dof];
  // Cornish–Fisher expansion around z = 1.959964
  const double z = 1.959963984540054, v = double(dof);
  return z + (z * z * z + z) / (4 * v) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * v * v);
}

std::vector<std::map<std::string, Aggregate>> aggregate(const GridResult& result, std::size_t cells) {
  std::vector<std::map<std::string, Aggregate>> out(cells);
  const auto totals = result.cell_totals(cells);
  parallel_for_each(std::size_t{0}, cells, [&](std::size_t c) {
    for (std::size_t mi = 0; mi < Metrics::count; ++mi) {
      const Moments& mo = totals[c].metrics[mi];
      Aggregate a;
      a.n = static_cast<std::size_t>(mo.n);
      a.mean = mo.n ? mo.mean : std::numeric_limits<double>::quiet_NaN();
      a.std = mo.n > 1 ? std::sqrt(mo.m2 / double(mo.n - 1)) : 0.0;
      a.ci95 = mo.n > 1 ? student_t975(a.n - 1) * a.std / std::sqrt(double(mo.n)) : 0.0;
      out[c][metric_names()[mi]] = a;
    }
  });
  return out;
}

}  // namespace delaylab
