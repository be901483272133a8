// Normal draws of K replicates: K scalar streams one after the other against
// K lanes in lockstep (random_lanes.hpp), the same numbers either way.
//
//   BM_normals_scalar/K   K RandomStream::normal() calls a step
//   BM_normals_lanes/K    one RandomLanes<K>::normal() call a step
//
//   build/bin/bench_rng --benchmark_min_time=0.5
#include <delaylab/random_lanes.hpp>

#include <benchmark/benchmark.h>

#include <array>
#include <utility>

namespace {

using delaylab::RandomLanes;
using delaylab::RandomStream;

template <std::size_t... k>
std::array<RandomStream, sizeof...(k)> streams(std::index_sequence<k...>) {
  return {RandomStream(RandomStream::derive_key(2026, {k}))...};
}

template <std::size_t K>
void BM_normals_scalar(benchmark::State& state) {
  auto s = streams(std::make_index_sequence<K>{});
  std::array<double, K> out{};
  for (auto _ : state) {
    for (std::size_t k = 0; k < K; ++k) out[k] = s[k].normal();
    benchmark::DoNotOptimize(out);
  }
  state.counters["normals_per_s"] = benchmark::Counter(double(K) * double(state.iterations()), benchmark::Counter::kIsRate);
}

template <std::size_t K>
void BM_normals_lanes(benchmark::State& state) {
  RandomLanes<K> lanes(streams(std::make_index_sequence<K>{}));
  std::array<double, K> out{};
  for (auto _ : state) {
    lanes.normal(out.data());
    benchmark::DoNotOptimize(out);
  }
  state.counters["normals_per_s"] = benchmark::Counter(double(K) * double(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_TEMPLATE(BM_normals_scalar, 4);
BENCHMARK_TEMPLATE(BM_normals_lanes, 4);
BENCHMARK_TEMPLATE(BM_normals_scalar, 8);
BENCHMARK_TEMPLATE(BM_normals_lanes, 8);

}  // namespace

BENCHMARK_MAIN();
