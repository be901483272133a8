// Sampled continuous plants (issue 14): what a FOPDT cell costs to build, and
// what its plant costs per sample against arx of the same order.
//
//   BM_sample_fopdt          sample_zoh of K e^(−7.5 s·s)/(10 s·s + 1) at Ts = 1 s
//                            (three matrix exponentials, the fractional split)
//   BM_build_cell/<plant>    resolving one cell of the Smith + PI loop and its
//                            Engine, as resolve_cells does once per cell
//   BM_loop/<plant>          one run of 20 000 samples of that loop, with the
//                            noise of smith-pi.toml, in a reused workspace
//
// <plant>: fopdt (ξ a load at the input, its default), fopdt_output (ξ at the
// output, as arx), and arx with the FOPDT's own sampled coefficients (order 2:
// A padded by the fractional dead time, B' with two coefficients, d = 7), so
// that predictor and controller do the same work in all three. Target: the
// FOPDT loop within 5 % of arx. Read ratios within one run:
//
//   build/bin/bench_models --benchmark_repetitions=6 --benchmark_enable_random_interleaving=true
#include "test_support.hpp"

#include "grid.hpp"
#include "runner.hpp"

#include <delaylab/continuous.hpp>

#include <benchmark/benchmark.h>

#include <string>

using namespace delaylab;

namespace {

constexpr long samples = 20000;

ContinuousModel fopdt_model() {
  ContinuousModel m;
  m.gain = 2.0;
  m.den = {10.0, 1.0};
  m.dead_time = 7.5;
  return m;
}

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + format_value(ParamValue(v[i]));
  return s + "]";
}

const std::string noise = "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";

std::string plant_section(const std::string& which) {
  if (which == "arx") {
    const ArxModel m = sample_zoh(fopdt_model(), 1.0);
    return "[plant]\nplugin = \"arx\"\na = " + list(m.a) + "\nb = " + list(m.b) + "\ndelay = " +
           std::to_string(m.delay) + "\n" + noise;
  }
  return "[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\ndisturbance_entry = \"" +
         std::string(which == "fopdt" ? "input" : "output") + "\"\n" + noise;
}

std::string experiment_text(const std::string& which) {
  return test::experiment(plant_section(which), "plugin = \"smith\"\n", "plugin = \"pid\"\nkp = 1.0\nti = 10.0\n",
                          test::setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.1\n", samples);
}

const char* const plants[] = {"fopdt", "fopdt_output", "arx"};

void BM_sample_fopdt(benchmark::State& state) {
  const ContinuousModel m = fopdt_model();
  for (auto _ : state) {
    ArxModel a = sample_zoh(m, 1.0);
    benchmark::DoNotOptimize(a.b.data());
  }
}
BENCHMARK(BM_sample_fopdt)->Unit(benchmark::kMicrosecond);

void BM_build_cell(benchmark::State& state) {
  const Grid grid = expand_grid(ExperimentDocument::parse_string(experiment_text(plants[state.range(0)]), "bench.toml"));
  for (auto _ : state) {
    std::vector<ResolvedCell> cells = resolve_cells(grid, test::registry());
    benchmark::DoNotOptimize(cells.data());
  }
  state.SetLabel(plants[state.range(0)]);
}
BENCHMARK(BM_build_cell)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_loop(benchmark::State& state) {
  const Experiment e = test::resolve(experiment_text(plants[state.range(0)]));
  const Engine engine(e);
  std::uint64_t rep = 0;
  Workspace ws;  // reused, as a grid worker does
  for (auto _ : state) {
    RunStatus st = engine.run_into(engine.run_key(0, rep++), ws);
    if (!st.ok()) state.SkipWithError(st.message.c_str());
    benchmark::DoNotOptimize(ws.trace().columns.data());
  }
  state.SetLabel(plants[state.range(0)]);
  state.counters["samples_per_s"] = benchmark::Counter(double(samples) * double(state.iterations()),
                                                       benchmark::Counter::kIsRate);
}
BENCHMARK(BM_loop)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
