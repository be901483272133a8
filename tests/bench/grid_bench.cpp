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

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <thread>
#include <utility>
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
// first wakes it. Each figure is the median over the iterations.
// On a shared machine that is bounded by the cores the process actually got,
// and a VM's two CPUs need not be equal: one whose physical core is busy
// with another guest can run this memory-bound loop a third slower, alone or
// beside ours, while plain arithmetic hardly notices (so arithmetic is no
// control). The control is the grid itself: two one-thread grids at once,
// on two std::threads pinned to the two CPUs, taking tA and tB:
//   cpu_speed_ratio      min(tA, tB) / max(tA, tB): 1 when the CPUs are equal
//   efficiency_bound     t1 · (1/tA + 1/tB) / 2: the most `efficiency` can be
//                        on these CPUs now
//   capacity_efficiency  (1/t2) / (1/tA + 1/tB): the share of that capacity
//                        the two-thread grid gets; what the runner loses
//                        (waking the worker, scheduling, the end of a grid)
// and two figures from process CPU time:
//   cores_used_J = cpuJ / tJ      process CPU time over wall time (J when the
//                                 machine gave us J cores)
//   cpu_ratio    = cpu1 / cpu2    1 when two threads cost no extra work
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The calling thread's CPUs, and pinning it to one of them.
cpu_set_t current_affinity() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof set, &set) != 0) throw std::runtime_error("pthread_getaffinity_np");
  return set;
}
void set_affinity(const cpu_set_t& set) {
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) throw std::runtime_error("pthread_setaffinity_np");
}
std::vector<int> cpus_of(const cpu_set_t& set) {
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return cpus;
}

// The one-thread grid on each of two CPUs at once, one pinned std::thread
// each; the seconds each took.
std::pair<double, double> run_pinned_pair(int cpu_a, int cpu_b) {
  double t[2] = {0, 0};
  std::thread threads[2];
  const int cpu[2] = {cpu_a, cpu_b};
  for (int k = 0; k < 2; ++k)
    threads[k] = std::thread([&t, k, c = cpu[k]] {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(c, &one);
      set_affinity(one);
      t[k] = run_once(1);
    });
  for (auto& th : threads) th.join();
  return {t[0], t[1]};
}

void BM_grid_parallel_efficiency(benchmark::State& state) {
  smith_pi();
  // TBB counts the CPUs (for its number of workers) on first use, from the
  // affinity of the thread using it: that must not be a pinned one
  run_once(2);
  const cpu_set_t all = current_affinity();
  const std::vector<int> cpus = cpus_of(all);
  if (cpus.size() < 2) {
    state.SkipWithError("needs two CPUs");
    return;
  }
  std::vector<double> efficiency, waking, bound, capacity, speed_ratio;
  double t1_sum = 0, t2_sum = 0, cpu1 = 0, cpu2 = 0;
  for (auto _ : state) {
    const auto [ta, tb] = run_pinned_pair(cpus[0], cpus[1]);
    // TBB's worker has gone to sleep during the pinned grids: the first
    // two-thread grid wakes it (a cost once per process in `delaylab run`),
    // the next one finds it awake
    const double t2_cold = run_once(2);
    const double p0 = process_cpu_seconds();
    const double t1 = run_once(1);
    const double p1 = process_cpu_seconds();
    const double t2 = run_once(2);
    cpu1 += p1 - p0;
    cpu2 += process_cpu_seconds() - p1;
    t1_sum += t1, t2_sum += t2;
    const double both = 1.0 / ta + 1.0 / tb;
    efficiency.push_back(t1 / (2.0 * t2));
    waking.push_back(t1 / (2.0 * t2_cold));
    bound.push_back(t1 * both / 2.0);
    capacity.push_back(1.0 / t2 / both);
    speed_ratio.push_back(std::min(ta, tb) / std::max(ta, tb));
  }
  const double n = double(state.iterations());
  state.counters["runs_per_s_1"] = double(runs) * n / t1_sum;
  state.counters["runs_per_s_2"] = double(runs) * n / t2_sum;
  state.counters["efficiency"] = median(efficiency);
  state.counters["efficiency_waking"] = median(waking);
  state.counters["efficiency_bound"] = median(bound);
  state.counters["capacity_efficiency"] = median(capacity);
  state.counters["cpu_speed_ratio"] = median(speed_ratio);
  state.counters["cores_used_1"] = cpu1 / t1_sum;
  state.counters["cores_used_2"] = cpu2 / t2_sum;
  state.counters["cpu_ratio"] = cpu1 / cpu2;
}
BENCHMARK(BM_grid_parallel_efficiency)->Unit(benchmark::kMillisecond)->UseRealTime();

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
  for (auto _ : state) benchmark::DoNotOptimize(compute_metrics(ws.trace(), window));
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

}  // namespace

BENCHMARK_MAIN();
