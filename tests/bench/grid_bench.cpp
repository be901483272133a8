// Grid throughput: 1000 runs (replicates) of the Smith + PI example
// (experiments/examples/smith-pi.toml, 300 samples each) through
// resolve_cells + run_grid, as `delaylab run` does without plots (no traces
// kept), on 1 and 2 threads; and the parallel efficiency
// throughput(2) / (2 · throughput(1)), target ≥ 0.9 on 2 cores. Per-core
// target: 50M samples/s. (Rendering a figure is bench_plot's.)
//
//   build/bin/bench_grid --benchmark_min_time=1
#include "test_support.hpp"

#include "grid.hpp"
#include "runner.hpp"

#include <benchmark/benchmark.h>

#include <time.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

using namespace delaylab;

namespace {

constexpr long runs = 1000;

struct Prepared {
  Grid grid;
  std::vector<ResolvedCell> cells;
  long samples = 0;
};

// The example as a one-cell grid of 1000 replicates (cells point into grid).
const Prepared& smith_pi() {
  static const std::unique_ptr<Prepared> p = [] {
    auto q = std::make_unique<Prepared>();
    ExperimentDocument doc = ExperimentDocument::parse_file(DELAYLAB_SOURCE_DIR "/experiments/examples/smith-pi.toml");
    doc.set("experiment.replicates=" + std::to_string(runs));
    q->grid = expand_grid(doc);
    q->cells = resolve_cells(q->grid, test::registry());
    q->samples = q->cells.front().experiment->samples;
    return q;
  }();
  return *p;
}

double run_once(unsigned jobs) {
  const Prepared& p = smith_pi();
  RunnerOptions opt;
  opt.jobs = jobs;
  const GridResult r = run_grid(p.cells, runs, opt);
  benchmark::DoNotOptimize(r.runs.data());
  if (r.failures() != 0) throw std::runtime_error("bench_grid: a run failed");
  return r.seconds;
}

void counters(benchmark::State& state, double iterations_runs) {
  const double samples = iterations_runs * double(smith_pi().samples);
  state.counters["runs_per_s"] = benchmark::Counter(iterations_runs, benchmark::Counter::kIsRate);
  state.counters["samples_per_s"] = benchmark::Counter(samples, benchmark::Counter::kIsRate);
}

// (a) 1000 runs per iteration on `jobs` threads.
void BM_grid_smith_pi(benchmark::State& state) {
  const unsigned jobs = static_cast<unsigned>(state.range(0));
  smith_pi();
  for (auto _ : state) run_once(jobs);
  counters(state, double(runs) * double(state.iterations()));
  state.counters["samples_per_s_per_thread"] =
      benchmark::Counter(double(runs) * double(state.iterations()) * double(smith_pi().samples) / double(jobs),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_grid_smith_pi)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// (b) parallel efficiency: 1 and 2 threads alternately in each iteration, so
// both see the same machine load; efficiency = t1 / (2 · t2) in wall time,
// with the thread pool awake; efficiency_waking the same for the grid that
// first wakes it.
// On a shared machine that is bounded by the cores the process actually got,
// so two load-independent figures come with it:
//   cores_used_J = cpuJ / tJ      process CPU time over wall time (J when the
//                                 machine gave us J cores)
//   cpu_ratio    = cpu1 / cpu2    1 when two threads cost no extra work (no
//                                 contention, no false sharing)
// and a control measured in the same iteration: independent arithmetic on
// plain std::threads, whose efficiency is the most the machine allows right
// now; relative_efficiency = efficiency / control_efficiency.
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// `total` units of independent work split over `threads` std::threads; seconds.
double control(int threads, long total) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> out(static_cast<std::size_t>(threads));
  std::vector<std::thread> pool;
  for (int j = 0; j < threads; ++j)
    pool.emplace_back([&out, j, n = total / threads] {
      double x = 1.0 + j;
      for (long i = 0; i < n; ++i) x = x * 0.999999 + 1e-7 * double(i & 7);  // a dependent chain: no memory, no vector units
      out[static_cast<std::size_t>(j)] = x;
    });
  for (auto& t : pool) t.join();
  benchmark::DoNotOptimize(out.data());
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// (c) the parts of one 300-sample run: the run alone (plugins built, loop,
// trace recorded), the metrics of its trace, and the run with T = 1 (building
// the plugins and the engine's per-run set-up).
void BM_one_run(benchmark::State& state) {
  const Engine& engine = *smith_pi().cells.front().engine;
  Workspace ws;
  std::uint64_t rep = 0;
  for (auto _ : state) benchmark::DoNotOptimize(engine.run_into(engine.run_key(0, rep++), ws));
}
BENCHMARK(BM_one_run)->Unit(benchmark::kMicrosecond);

void BM_one_run_metrics(benchmark::State& state) {
  const Engine& engine = *smith_pi().cells.front().engine;
  Workspace ws;
  engine.run_into(engine.run_key(0, 0), ws);
  const MetricsWindow window = metrics_window(engine.experiment());
  for (auto _ : state) benchmark::DoNotOptimize(compute_metrics(ws.trace, window));
}
BENCHMARK(BM_one_run_metrics)->Unit(benchmark::kMicrosecond);

void BM_one_run_setup(benchmark::State& state) {
  ExperimentDocument doc = ExperimentDocument::parse_file(DELAYLAB_SOURCE_DIR "/experiments/examples/smith-pi.toml");
  doc.set("experiment.samples=1");
  const Experiment e = doc.resolve(test::registry());
  const Engine engine(e);
  Workspace ws;
  std::uint64_t rep = 0;
  for (auto _ : state) benchmark::DoNotOptimize(engine.run_into(engine.run_key(0, rep++), ws));
}
BENCHMARK(BM_one_run_setup)->Unit(benchmark::kMicrosecond);

void BM_grid_parallel_efficiency(benchmark::State& state) {
  smith_pi();
  constexpr long control_work = 8'000'000;  // ≈ the duration of one grid on one thread
  double t1 = 0, t2 = 0, t2_cold = 0, cpu1 = 0, cpu2 = 0, c1 = 0, c2 = 0;
  for (auto _ : state) {
    c1 += control(1, control_work);
    c2 += control(2, control_work);
    // TBB's worker thread has gone to sleep during the control: the first
    // grid wakes it (a cost once per process in `delaylab run`), the next
    // ones find it awake
    t2_cold += run_once(2);
    const double p0 = process_cpu_seconds();
    t1 += run_once(1);
    const double p1 = process_cpu_seconds();
    t2 += run_once(2);
    cpu1 += p1 - p0;
    cpu2 += process_cpu_seconds() - p1;
  }
  const double n = double(state.iterations());
  const double efficiency = t1 / (2.0 * t2), control_efficiency = c1 / (2.0 * c2);
  state.counters["runs_per_s_1"] = double(runs) * n / t1;
  state.counters["runs_per_s_2"] = double(runs) * n / t2;
  state.counters["efficiency"] = efficiency;
  state.counters["efficiency_waking"] = t1 / (2.0 * t2_cold);
  state.counters["control_efficiency"] = control_efficiency;
  state.counters["relative_efficiency"] = efficiency / control_efficiency;
  state.counters["cores_used_1"] = cpu1 / t1;
  state.counters["cores_used_2"] = cpu2 / t2;
  state.counters["cpu_ratio"] = cpu1 / cpu2;
}
BENCHMARK(BM_grid_parallel_efficiency)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
