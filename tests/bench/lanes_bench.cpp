// What lanes (<delaylab/lanes.hpp>) gain, grid by grid: each grid through
// run_grid on one thread with lanes on and with every run alone (--lanes
// off), the two in turn, and the median ratio of their times
// (`lanes_over_alone`, below 1 when lanes are faster). The grids, each
// the Fig. 4 grid at 50 replicates of 2000 samples:
//
//   w1        as the paper's file has it (bench_w1's W1);
//   limited   the PI limited to |u| ≤ 0.5 (saturating after the set-point
//             step): the nonlinear loop, the limits and the conditional
//             integration lane by lane;
//   tv_kfp    its 13 cells of the time-varying KFP alone (Eqs. 8-12 every sample);
//   loads     with three disturbances summed into ξ: white noise, a
//             stationary ar1 (φ = 0.9) and random steps, each drawing from
//             its own stream (the disturbances' lanes).
//
//   build/bin/bench_lanes --benchmark_min_time=2
#include "test_support.hpp"

#include "grid.hpp"
#include "runner.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iterator>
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

std::unique_ptr<Prepared> prepare(const std::vector<std::string>& overrides, bool tv_only, const std::string& more = "") {
  auto p = std::make_unique<Prepared>();
  const std::string file = DELAYLAB_SOURCE_DIR "/experiments/walgama1989/fig04-variance-pi.toml";
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ExperimentDocument doc = ExperimentDocument::parse_string(text + more, file);
  doc.set("experiment.replicates=50");
  for (const auto& o : overrides) doc.set(o);
  p->grid = expand_grid(doc);
  p->cells = resolve_cells(p->grid, test::registry());
  if (tv_only) {
    std::vector<ResolvedCell> kept;
    for (auto& c : p->cells)
      if (c.experiment->predictor.entry->name == "kfp" && c.experiment->predictor.params.string("mode") == "time-varying")
        kept.push_back(std::move(c));
    if (kept.size() != 13) throw std::runtime_error("bench_lanes: Fig. 4 no longer has 13 time-varying KFP cells");
    p->cells = std::move(kept);
  }
  return p;
}

const Prepared& workload(int which) {
  static const std::unique_ptr<Prepared> w1 = prepare({}, false);
  static const std::unique_ptr<Prepared> limited = prepare({"controller.u_min=-0.5", "controller.u_max=0.5"}, false);
  static const std::unique_ptr<Prepared> tv = prepare({}, true);
  static const std::unique_ptr<Prepared> loads = prepare(
      {}, false,
      "\n[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n"
      "[[disturbance]]\nplugin = \"ar1\"\nphi = 0.9\nvariance = 0.01\n"
      "[[disturbance]]\nplugin = \"random_steps\"\nrate = 0.01\nsize = 0.1\n");
  return which == 0 ? *w1 : which == 1 ? *limited : which == 2 ? *tv : *loads;
}

double grid_seconds(const Prepared& p, bool lanes) {
  RunnerOptions opt;
  opt.jobs = 1;
  opt.lanes = lanes;
  const auto t0 = std::chrono::steady_clock::now();
  const GridResult r = run_grid(p.cells, 50, opt);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.failures() != 0) throw std::runtime_error("bench_lanes: a run failed");
  return s;
}

// Arg: 0 w1, 1 limited, 2 tv_kfp, 3 loads
void BM_lanes_over_alone(benchmark::State& state) {
  const Prepared& p = workload(static_cast<int>(state.range(0)));
  std::vector<double> ratios;
  for (auto _ : state) ratios.push_back(grid_seconds(p, true) / grid_seconds(p, false));
  std::sort(ratios.begin(), ratios.end());
  state.counters["lanes_over_alone"] = ratios.empty() ? 0.0 : ratios[ratios.size() / 2];
  const char* labels[] = {"w1", "limited", "tv_kfp", "loads"};
  state.SetLabel(labels[state.range(0)]);
}
BENCHMARK(BM_lanes_over_alone)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
