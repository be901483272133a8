// The result store's overhead (issue 13, target < 3 %): a 10^5-run grid of
// the Smith + PI example (300 samples a run) on one thread, held in memory
// (run_grid) against the same chunks committed to a fresh results.sqlite as
// they finish and combined (what `delaylab run` does, grid_execution.cpp).
// The two alternate within each iteration, so that both see the same
// machine load; `overhead` is the median over the iterations of
// t_store / t_memory − 1 in wall time, and `cpu_overhead` the same in the
// process's CPU time (which a loaded machine disturbs less).
//
//   build/bin/bench_store --benchmark_min_time=1
#include "test_support.hpp"

#include "chunks.hpp"
#include "grid.hpp"
#include "result_store.hpp"
#include "runner.hpp"

#include <benchmark/benchmark.h>

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

using namespace delaylab;
namespace fs = std::filesystem;

namespace {

constexpr long runs = 100000;

struct Prepared {
  Grid grid;
  std::vector<ResolvedCell> cells;
};

const Prepared& smith_pi() {
  static const std::unique_ptr<Prepared> p = [] {
    auto q = std::make_unique<Prepared>();
    ExperimentDocument doc = ExperimentDocument::parse_file(DELAYLAB_SOURCE_DIR "/experiments/examples/smith-pi.toml");
    doc.set("experiment.replicates=" + std::to_string(runs));
    q->grid = expand_grid(doc);
    q->cells = resolve_cells(q->grid, test::registry());
    return q;
  }();
  return *p;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double in_memory() {
  RunnerOptions opt;
  opt.jobs = 1;
  const auto t0 = std::chrono::steady_clock::now();
  const GridResult r = run_grid(smith_pi().cells, runs, opt);
  benchmark::DoNotOptimize(r.totals.data());
  if (r.failures() != 0) throw std::runtime_error("bench_store: a run failed");
  return seconds_since(t0);
}

double with_store() {
  const Prepared& p = smith_pi();
  RunnerOptions opt;
  opt.jobs = 1;
  const fs::path dir = fs::temp_directory_path() / ("delaylab_bench_store_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto t0 = std::chrono::steady_clock::now();
  const ChunkPlan plan = plan_chunks(p.cells, runs, opt);
  double seconds = 0;
  {
    ResultStore store = ResultStore::create(dir / store_file_name, identity_of(p.cells, plan, opt.keep_runs), {}, {});
    GridAccumulator acc(plan, opt.keep_runs);
    std::vector<std::size_t> all(plan.count());
    for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
    run_chunks(p.cells, plan, all, opt, [&](ChunkResult&& c) {
      store.commit(c);
      acc.add(std::move(c));
    });
    const GridResult r = grid_result(std::move(acc));
    benchmark::DoNotOptimize(r.totals.data());
  }  // closing folds the WAL into the file: part of the cost
  seconds = seconds_since(t0);
  fs::remove_all(dir);
  return seconds;
}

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

void BM_store_overhead(benchmark::State& state) {
  smith_pi();
  std::vector<double> ratios, cpu_ratios, memory, store;
  for (auto _ : state) {
    const double c0 = process_cpu_seconds();
    const double m = in_memory();
    const double c1 = process_cpu_seconds();
    const double s = with_store();
    const double c2 = process_cpu_seconds();
    memory.push_back(m);
    store.push_back(s);
    ratios.push_back(s / m);
    cpu_ratios.push_back((c2 - c1) / (c1 - c0));
  }
  state.counters["cpu_overhead"] = median(cpu_ratios) - 1.0;
  state.counters["memory_s"] = median(memory);
  state.counters["store_s"] = median(store);
  state.counters["overhead"] = median(ratios) - 1.0;
}
BENCHMARK(BM_store_overhead)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(7);

}  // namespace

BENCHMARK_MAIN();
