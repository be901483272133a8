// W1 of issue 29: the Fig. 4 grid (33 cells × 50 replicates × 2000 samples)
// through resolve_cells + run_grid on one thread, as `delaylab run --jobs 1`
// runs it (records kept, no traces: the figures plot cell means), against
// the same work hand-fused (w1_fused.hpp: one loop per predictor, metrics on
// the fly, nothing recorded). Target of the issue: the grid ≤ 1.0× the fused
// loop. BM_w1_ratio runs the two in turn in each iteration, so that both see
// the same machine: its `grid_over_fused` is the median of the ratios.
//
//   build/bin/bench_w1 --benchmark_min_time=2
#include "test_support.hpp"
#include "w1_fused.hpp"

#include "grid.hpp"
#include "runner.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using namespace delaylab;

namespace {

struct Prepared {
  Grid grid;
  std::vector<ResolvedCell> cells;
};

const Prepared& fig04() {
  static const std::unique_ptr<Prepared> p = [] {
    auto q = std::make_unique<Prepared>();
    ExperimentDocument doc =
        ExperimentDocument::parse_file(DELAYLAB_SOURCE_DIR "/experiments/walgama1989/fig04-variance-pi.toml");
    doc.set("experiment.replicates=" + std::to_string(w1::replicates));
    q->grid = expand_grid(doc);
    q->cells = resolve_cells(q->grid, test::registry());
    if (q->cells.size() != w1::cells().size()) throw std::runtime_error("bench_w1: Fig. 4 is not the grid w1_fused.hpp knows");
    return q;
  }();
  return *p;
}

GridResult grid_once(bool lanes = true) {
  RunnerOptions opt;
  opt.jobs = 1;
  opt.lanes = lanes;
  GridResult r = run_grid(fig04().cells, w1::replicates, opt);
  if (r.failures() != 0) throw std::runtime_error("bench_w1: a run failed");
  return r;
}

double seconds_of(auto&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void samples_counter(benchmark::State& state) {
  const double per = double(w1::cells().size()) * double(w1::replicates) * double(w1::samples);
  state.counters["samples_per_s"] = benchmark::Counter(per * double(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_w1_grid(benchmark::State& state) {
  fig04();
  for (auto _ : state) benchmark::DoNotOptimize(grid_once().totals.data());
  samples_counter(state);
}
BENCHMARK(BM_w1_grid)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with each run alone (--lanes off)
void BM_w1_grid_alone(benchmark::State& state) {
  fig04();
  for (auto _ : state) benchmark::DoNotOptimize(grid_once(false).totals.data());
  samples_counter(state);
}
BENCHMARK(BM_w1_grid_alone)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_w1_fused(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(w1::run_all().data());
  samples_counter(state);
}
BENCHMARK(BM_w1_fused)->Unit(benchmark::kMillisecond)->UseRealTime();

// The two in turn; and, once, that they computed the same thing: each cell's
// mean var_e and var_du agree to 1e-9 relative (the runs agree up to
// rounding, and so must their means over the same 50 seeds).
void BM_w1_ratio(benchmark::State& state) {
  fig04();
  {
    const GridResult g = grid_once();
    const auto agg = aggregate(g, fig04().cells.size());
    const auto fused = w1::run_all();
    for (std::size_t c = 0; c < fused.size(); ++c)
      for (const auto& [name, value] : {std::pair{"var_e", fused[c].var_e}, std::pair{"var_du", fused[c].var_du}}) {
        const double engine = agg[c].at(name).mean;
        if (!(std::fabs(engine - value) <= 1e-9 * std::fabs(engine)))
          throw std::runtime_error("bench_w1: cell " + std::to_string(c) + " " + name + ": grid " +
                                   std::to_string(engine) + ", fused " + std::to_string(value));
      }
  }
  std::vector<double> ratios;
  for (auto _ : state) {
    const double tg = seconds_of([] { benchmark::DoNotOptimize(grid_once().totals.data()); });
    const double tf = seconds_of([] { benchmark::DoNotOptimize(w1::run_all().data()); });
    ratios.push_back(tg / tf);
  }
  std::sort(ratios.begin(), ratios.end());
  state.counters["grid_over_fused"] = ratios.empty() ? 0.0 : ratios[ratios.size() / 2];
}
BENCHMARK(BM_w1_ratio)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
