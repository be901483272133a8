#include "runner.hpp"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>

namespace delaylab {

std::vector<ResolvedCell> resolve_cells(const Grid& grid, const PluginRegistry& registry) {
  // in parallel (each cell builds its plugins once to check them); the
  // error reported is the first cell's, whatever the scheduling
  std::vector<ResolvedCell> out(grid.cells.size());
  std::vector<std::exception_ptr> errors(grid.cells.size());
  tbb::parallel_for(std::size_t{0}, grid.cells.size(), [&](std::size_t i) {
    try {
      ResolvedCell& r = out[i];
      r.cell = &grid.cells[i];
      r.experiment = std::make_unique<Experiment>(grid.cells[i].document.resolve(registry));
      r.engine = std::make_unique<Engine>(*r.experiment);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

std::size_t GridResult::failures() const {
  std::size_t n = 0;
  for (const auto& r : runs) n += r.status.failed();
  return n;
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

void print_progress(Progress mode, std::size_t done, std::size_t total, double elapsed) {
  const double rate = elapsed > 0 ? double(done) / elapsed : 0.0;
  const double eta = rate > 0 ? double(total - done) / rate : 0.0;
  if (mode == Progress::bar) {
    const int width = 30;
    const int filled = total ? int(double(width) * double(done) / double(total)) : width;
    std::fprintf(stderr, "\r  [%.*s%*s] %zu/%zu runs  %.0f runs/s  ETA %.1fs ", filled,
                 "##############################", width - filled, "", done, total, rate, eta);
    if (done == total) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "  %zu/%zu runs done (%.0f runs/s, ETA %.1fs)\n", done, total, rate, eta);
  }
  std::fflush(stderr);
}
}  // namespace

GridResult run_grid(const std::vector<ResolvedCell>& cells, long replicates, const RunnerOptions& opt) {
  GridResult result;
  result.replicates = replicates;
  const std::size_t R = static_cast<std::size_t>(replicates);
  const std::size_t total = cells.size() * R;
  result.runs.resize(total);
  const auto t0 = std::chrono::steady_clock::now();
  const unsigned jobs = opt.jobs ? opt.jobs : static_cast<unsigned>(tbb::info::default_concurrency());
  // Runs done, counted by each thread on a cache line of its own, summed by
  // the progress display: both threads adding to one counter after every
  // microseconds-long run cost the grid 2–3% of its parallel efficiency, and
  // batching the additions needed a clock read per run.
  struct alignas(64) Count {
    std::atomic<std::size_t> runs{0};
  };
  std::vector<Count> done(jobs);
  const auto runs_done = [&done] {
    std::size_t n = 0;
    for (const auto& c : done) n += c.runs.load(std::memory_order_relaxed);
    return n;
  };

  auto work = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, total), [&](const tbb::blocked_range<std::size_t>& range) {
      Workspace& ws = thread_workspace();  // reused from run to run
      const Trace& trace = ws.trace();
      std::atomic<std::size_t>& counted = done[static_cast<std::size_t>(tbb::this_task_arena::current_thread_index())].runs;
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        if (opt.stop && opt.stop->load(std::memory_order_relaxed)) return;
        const std::size_t c = i / R;
        const long rep = static_cast<long>(i % R);
        RunRecord& rec = result.runs[i];
        rec.cell = c;
        rec.replicate = rep;
        const Engine& engine = *cells[c].engine;
        rec.key = engine.run_key(c, static_cast<std::uint64_t>(rep));
        if (!opt.skip_cells.empty() && opt.skip_cells[c]) {  // analysed exactly instead
          rec.status.code = RunStatus::Code::not_run;
          counted.store(counted.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
          continue;
        }
        rec.status = engine.run_into(rec.key, ws);
        static const Trace no_trace;  // a failed run has no metrics (NaN), not those of the part that ran
        rec.metrics = compute_metrics(rec.status.ok() ? trace : no_trace, metrics_window(engine.experiment()));
        if (opt.keep_trace && opt.on_trace && opt.keep_trace(c, rep)) opt.on_trace(c, rep, trace);
        counted.store(counted.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // one writer
      }
    });
  };

  tbb::task_arena arena(static_cast<int>(jobs));
  if (opt.progress == Progress::none) {
    arena.execute(work);
  } else {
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
  const std::size_t R = static_cast<std::size_t>(result.replicates);
  for (std::size_t c = 0; c < cells; ++c) {
    for (std::size_t mi = 0; mi < Metrics::count; ++mi) {
      const std::string& name = metric_names()[mi];
      double s = 0, s2 = 0;
      std::size_t n = 0;
      for (std::size_t r = 0; r < R; ++r) {  // fixed order: the same sums for any scheduling
        const RunRecord& rec = result.runs[c * R + r];
        if (!rec.status.ok()) continue;
        const double v = rec.metrics[mi];
        if (!std::isfinite(v)) continue;
        s += v;
        ++n;
      }
      Aggregate a;
      a.n = n;
      a.mean = n ? s / double(n) : std::numeric_limits<double>::quiet_NaN();
      for (std::size_t r = 0; r < R && n; ++r) {
        const RunRecord& rec = result.runs[c * R + r];
        if (!rec.status.ok() || !std::isfinite(rec.metrics[mi])) continue;
        s2 += (rec.metrics[mi] - a.mean) * (rec.metrics[mi] - a.mean);
      }
      a.std = n > 1 ? std::sqrt(s2 / double(n - 1)) : 0.0;
      a.ci95 = n > 1 ? student_t975(n - 1) * a.std / std::sqrt(double(n)) : 0.0;
      out[c][name] = a;
    }
  }
  return out;
}

}  // namespace delaylab
