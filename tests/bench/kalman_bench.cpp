// One KFP step (measurement update + time update), dense vs structured,
// time-varying and steady-state, for n ∈ {1, 2, 3} and d ∈ {1, 3, 10, 30, 100}.
// Targets ("Implementation of the KFP"): structured TV ≥ 6× dense at n = 1,
// d = 3 and ≥ 30× at d = 100; the structured SS step linear in d.
#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

using namespace delaylab;

namespace {

// Stable plants: the paper's first- and second-order ones, and poles 0.9, 0.8, 0.7.
ArxModel plant(int n, int d) {
  switch (n) {
    case 1: return {{-0.9321}, {-0.1717}, d, 1.0};
    case 2: return {{-1.8954, 0.8981}, {0.7975, -0.7758}, d, 1.0};
    default: return {{-2.4, 1.91, -0.504}, {0.2, 0.1, 0.05}, d, 1.0};
  }
}

std::vector<double> noise_samples(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> v(1024);
  for (double& x : v) x = g(rng);
  return v;
}

template <class Filter>
void run_steps(benchmark::State& state, Filter& filter) {
  const std::vector<double> y = noise_samples(1), u = noise_samples(2);
  std::size_t t = 0;
  for (auto _ : state) {
    filter.measurement_update(y[t & 1023]);
    filter.time_update(u[t & 1023]);
    benchmark::DoNotOptimize(filter.x_hat().data());
    ++t;
  }
  state.counters["N"] = static_cast<double>(filter.model().size());
}

void time_varying(benchmark::State& state, Implementation impl) {
  const StateSpace ss = augmented_state_space(plant(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))));
  KalmanFilter filter(ss, {0.001, 0.1}, impl);
  run_steps(state, filter);
}

void steady_state(benchmark::State& state, Implementation impl) {
  const StateSpace ss = augmented_state_space(plant(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))));
  SteadyStateKalmanFilter filter(ss, {0.001, 0.1}, impl);
  run_steps(state, filter);
}

const std::vector<std::vector<int64_t>> grid = {{1, 2, 3}, {1, 3, 10, 30, 100}};

}  // namespace

BENCHMARK_CAPTURE(time_varying, dense, Implementation::dense)->ArgNames({"n", "d"})->ArgsProduct(grid);
BENCHMARK_CAPTURE(time_varying, structured, Implementation::structured)->ArgNames({"n", "d"})->ArgsProduct(grid);
BENCHMARK_CAPTURE(steady_state, dense, Implementation::dense)->ArgNames({"n", "d"})->ArgsProduct(grid);
BENCHMARK_CAPTURE(steady_state, structured, Implementation::structured)->ArgNames({"n", "d"})->ArgsProduct(grid);

BENCHMARK_MAIN();
