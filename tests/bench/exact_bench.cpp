// The exact analysis (core/src/host/analysis/exact.hpp) of the paper's first-order
// loop, KFP (steady state, Rw/Rv = 0.01) + PI, with the noise of Figs. 3-4:
//
//   BM_exact_cell/stability   composition and poles
//   BM_exact_cell/exact       + Lyapunov variances, offsets, margins (method = "exact")
//   BM_exact_cell/expected    + the expected windowed metrics over 2000 samples (method = "both")
//   BM_exact_grid             a 31-cell Rw/Rv sweep with method = "exact" through analyze_cells
//                             on every core: the grid time of `delaylab run` (target < 10 ms)
//   BM_exact_curve_10000      the same for a 10 000-point Fig. 4 curve
//
//   build/bin/bench_exact --benchmark_min_time=0.5
#include "test_support.hpp"

#include "exact.hpp"
#include "exact_cells.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

using namespace delaylab;

namespace {

const std::string fig4 = std::string("[experiment]\nname = \"bench\"\nsamples = 2000\nmethod = \"exact\"\n") +
                         test::first_order_plant + "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n" +
                         "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.01\n[controller]\n" + test::pi_controller +
                         test::setpoint_step + "[metrics]\nstart = 100\n";

void BM_exact_cell(benchmark::State& state) {
  static const Experiment e = test::resolve(fig4);
  const auto depth = static_cast<ExactDepth>(state.range(0));
  for (auto _ : state) {
    const ExactAnalysis a = analyze_exactly(e, depth);
    benchmark::DoNotOptimize(a.spectral_radius);
  }
}
BENCHMARK(BM_exact_cell)
    ->Arg(static_cast<int>(ExactDepth::stability))
    ->Arg(static_cast<int>(ExactDepth::exact))
    ->Arg(static_cast<int>(ExactDepth::expected))
    ->ArgName("depth")
    ->Unit(benchmark::kMicrosecond);

struct Sweep {
  Grid grid;
  std::vector<ResolvedCell> cells;
};
std::unique_ptr<Sweep> sweep(int points) {
  auto s = std::make_unique<Sweep>();
  ExperimentDocument doc =
      ExperimentDocument::parse_string(fig4 + "[grid]\n\"predictor.rw_over_rv\" = { logspace = [-4, 2, " +
                                           std::to_string(points) + "] }\n",
                                       "bench.toml");
  s->grid = expand_grid(doc);
  s->cells = resolve_cells(s->grid, test::registry());
  return s;
}

void BM_exact_grid(benchmark::State& state) {
  static const auto s = sweep(31);
  for (auto _ : state) {
    analyze_cells(s->cells, 0);
    benchmark::DoNotOptimize(s->cells.front().exact.get());
  }
  state.counters["cells"] = static_cast<double>(s->cells.size());
}
BENCHMARK(BM_exact_grid)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_exact_curve_10000(benchmark::State& state) {
  static const auto s = sweep(10000);
  for (auto _ : state) {
    analyze_cells(s->cells, 0);
    benchmark::DoNotOptimize(s->cells.front().exact.get());
  }
  state.counters["cells"] = static_cast<double>(s->cells.size());
}
BENCHMARK(BM_exact_curve_10000)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
