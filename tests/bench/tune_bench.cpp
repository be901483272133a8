// `delaylab tune` (core/src/host/tune/tune.hpp) on one first-order cell, two
// knobs, exact metrics (issue 27's target: well under 100 ms):
//
//   BM_tune_kfp_pi     the paper's plant, KFP (steady state) + PI: kp and ti
//                      for the least exact var(e) under Ms ≤ 1.6
//   BM_tune_fopdt_pi   FOPDT K = 1, τ = 10 s, θ = 5 s, PI alone: kp and ti for
//                      the least load ISE under Ms ≤ 1.4 (the Ms bound active)
//
//   build/bin/bench_tune --benchmark_min_time=1
#include "test_support.hpp"

#include "grid.hpp"
#include "tune.hpp"

#include <benchmark/benchmark.h>

#include <string>

using namespace delaylab;

namespace {

const std::string kfp_pi =
    std::string("[experiment]\nname = \"bench\"\nsamples = 2000\nmethod = \"exact\"\n") + test::first_order_plant +
    "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n[predictor]\nplugin = \"kfp\"\nmode = "
    "\"steady-state\"\nrw_over_rv = 0.01\n[controller]\n" +
    test::pi_controller +
    "[tune]\nvary = { \"controller.kp\" = [-3.0, -0.1], \"controller.ti\" = { min = 2.0, max = 100.0, log = true } }\n"
    "minimize = \"exact_var_e\"\nsubject_to = [\"exact_ms <= 1.6\"]\n";

const std::string fopdt_pi =
    "[experiment]\nname = \"bench\"\nsamples = 400\nmethod = \"exact\"\n[plant]\nplugin = \"fopdt\"\ngain = 1.0\n"
    "tau = 10.0\ntheta = 5.0\nts = 1.0\n[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"pid\"\nkp = 1.0\n"
    "ti = 10.0\n[tune]\nvary = { \"controller.kp\" = [0.05, 5.0], \"controller.ti\" = { min = 1.0, max = 100.0, log = "
    "true } }\nminimize = \"exact_ise_load\"\nsubject_to = [\"exact_ms <= 1.4\"]\n";

void tune_one(benchmark::State& state, const std::string& toml) {
  const ExperimentDocument doc = ExperimentDocument::parse_string(toml, "bench.toml");
  const TuneSpec spec = *parse_tune(doc);
  const Grid grid = expand_grid(doc);
  std::size_t candidates = 0;
  for (auto _ : state) {
    const TuneResult r = tune_cell(grid.cells[0], spec, test::registry());
    benchmark::DoNotOptimize(r.best.criterion);
    candidates = r.history.size();
  }
  state.counters["candidates"] = static_cast<double>(candidates);
}

void BM_tune_kfp_pi(benchmark::State& state) { tune_one(state, kfp_pi); }
void BM_tune_fopdt_pi(benchmark::State& state) { tune_one(state, fopdt_pi); }
BENCHMARK(BM_tune_kfp_pi)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_tune_fopdt_pi)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
