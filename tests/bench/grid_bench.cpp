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
// both see the same machine load; efficiency = t1 / (2 · t2) in wall time.
// On a shared machine that is bounded by the cores the process actually got,
// so the process CPU time is reported too: cores_used_J = cpuJ / tJ (J when
// the machine gave us J cores), and cpu_ratio = cpu1 / cpu2 (1 when running on two
// threads costs no extra work: no contention, no false sharing).
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

void BM_grid_parallel_efficiency(benchmark::State& state) {
  smith_pi();
  double t1 = 0, t2 = 0, cpu1 = 0, cpu2 = 0;
  for (auto _ : state) {
    double c0 = process_cpu_seconds();
    t1 += run_once(1);
    double c1 = process_cpu_seconds();
    t2 += run_once(2);
    cpu1 += c1 - c0;
    cpu2 += process_cpu_seconds() - c1;
  }
  const double n = double(state.iterations());
  state.counters["runs_per_s_1"] = double(runs) * n / t1;
  state.counters["runs_per_s_2"] = double(runs) * n / t2;
  state.counters["efficiency"] = t1 / (2.0 * t2);
  state.counters["cores_used_1"] = cpu1 / t1;
  state.counters["cores_used_2"] = cpu2 / t2;
  state.counters["cpu_ratio"] = cpu1 / cpu2;
}
BENCHMARK(BM_grid_parallel_efficiency)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
