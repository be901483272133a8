// The Smith + PI loop of experiments/examples/smith-pi.toml through the loaded
// plugins (Engine::run), against the same arithmetic hand-fused into one
// function. Both draw the same two normals per sample and record the same
// eight columns (t and y*(t) once: they are the same in every run, and the
// engine keeps them from one run of an experiment to the next). Target
// (issue 2): the plugin loop within 1.5x of the fused one.
#include "test_support.hpp"

#include <delaylab/rng.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

using namespace delaylab;

namespace {
constexpr long samples = 20000;

const Experiment& smith_pi() {
  static const Experiment e = [] {
    ExperimentDocument doc = ExperimentDocument::parse_file(DELAYLAB_SOURCE_DIR "/experiments/examples/smith-pi.toml");
    doc.set("experiment.samples=" + std::to_string(samples));
    return doc.resolve(test::registry());
  }();
  return e;
}

void BM_plugin_loop(benchmark::State& state) {
  const Engine engine(smith_pi());
  std::uint64_t rep = 0;
  Workspace ws;  // reused, as a grid worker does
  for (auto _ : state) {
    RunStatus st = engine.run_into(engine.run_key(0, rep++), ws);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(ws.trace().columns.data());
  }
  state.counters["samples_per_s"] = benchmark::Counter(double(samples) * double(state.iterations()),
                                                       benchmark::Counter::kIsRate);
}
BENCHMARK(BM_plugin_loop)->Unit(benchmark::kMicrosecond);

// y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) + 0.9329 ξ(t), Smith predictor (α = 1), PI:
// the arithmetic of the plugins and the engine for this experiment, with no
// generality left: the plant's noise draws in the same order, all d + 1
// predictions ŷ(t+i|t) (the Smith predictor provides them), the PI's limit
// tests (±∞ here), and the engine's tests for non-finite values: y, y_true,
// ŷ and u as the engine does them, ξ and y_f (which it tests a block at a
// time) here every sample, which costs the fused loop less.
// Noise = false leaves the noise out, to show what the generator costs here.
template <bool Noise>
void fused(std::uint64_t key, std::vector<std::vector<double>>& cols) {
  constexpr int d = 3;
  const RandomStream root(key);
  RandomStream plant_rng = root.substream(0);
  const double a = 0.9321, b = -0.1717, c = 0.9329, sw = std::sqrt(0.001), sv = std::sqrt(0.1);
  const double kp = -1.36, ti = 14.2, u_min = -HUGE_VAL, u_max = HUGE_VAL;
  double x[d + 1] = {}, m[d + 1] = {}, yhat[d + 1] = {}, dist = 0.0, integral = 0.0;
  for (long t = 0; t < samples; ++t) {
    const std::size_t i = static_cast<std::size_t>(t);
    const double xi = t >= 100 ? 0.4 : 0.0;
    dist = c * xi + a * dist;
    const double y_true = x[d] + dist;
    const double y = Noise ? y_true + sv * plant_rng.normal() : y_true;
    if (non_finite_value(y) | non_finite_value(y_true)) break;
    const double yf = y - m[d];
    for (int k = 0; k <= d; ++k) yhat[k] = m[d - k] + yf;
    if (non_finite_value(yhat[d]) | non_finite_value(yf) | non_finite_value(xi)) break;
    const double sp = t >= 10 ? 1.0 : 0.0;
    const double e = sp - yhat[d];
    const double next_integral = integral + e;
    double u = kp * (e + next_integral / ti);
    if (u > u_max)
      u = u_max;
    else if (u < u_min)
      u = u_min;
    else
      integral = next_integral;
    if (non_finite_value(u)) break;
    for (int k = d; k > 0; --k) m[k] = m[k - 1];
    m[0] = a * m[0] + b * u;
    const double w = Noise ? sw * plant_rng.normal() : 0.0;
    for (int k = d; k > 0; --k) x[k] = x[k - 1];
    x[0] = a * x[0] + w + b * u;
    cols[1][i] = y, cols[2][i] = y_true;  // t and y*(t) are written once, as the engine keeps them
    cols[4][i] = u, cols[5][i] = xi, cols[6][i] = yhat[d], cols[7][i] = yf;
  }
}

template <bool Noise>
void BM_hand_fused(benchmark::State& state) {
  std::uint64_t rep = 0;
  std::vector<std::vector<double>> cols(8, std::vector<double>(samples));
  for (long t = 0; t < samples; ++t) {  // the same in every run
    cols[0][std::size_t(t)] = double(t);
    cols[3][std::size_t(t)] = t >= 10 ? 1.0 : 0.0;
  }
  for (auto _ : state) {
    fused<Noise>(RandomStream::derive_key(1, {0, rep++}), cols);
    benchmark::DoNotOptimize(cols.data());
  }
  state.counters["samples_per_s"] = benchmark::Counter(double(samples) * double(state.iterations()),
                                                       benchmark::Counter::kIsRate);
}
BENCHMARK(BM_hand_fused<true>)->Name("BM_hand_fused")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_hand_fused<false>)->Name("BM_hand_fused_without_noise")->Unit(benchmark::kMicrosecond);
}  // namespace

BENCHMARK_MAIN();
