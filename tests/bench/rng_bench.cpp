// Normal draws of K replicates: K scalar streams one after the other against
// K lanes in lockstep (random_lanes.hpp), the same numbers either way.
//
//   BM_normals_scalar/K   K RandomStream::normal() calls a step
//   BM_normals_lanes/K    one RandomLanes<K>::normal() call a step
//   BM_normals_four       RandomLanes<4>::normals(), a plugin's lanes' draw, a step
//   BM_fill_normals/wide  a block of 128 steps by RandomLanes<4>::fill_normals, on the
//                         baseline's loop (0) and on AVX2's (1)
//
//   build/bin/bench_rng --benchmark_min_time=0.5
#include <delaylab/random_lanes.hpp>

#include <benchmark/benchmark.h>

#include <array>
#include <vector>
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

void BM_normals_four(benchmark::State& state) {
  RandomLanes<4> lanes(streams(std::make_index_sequence<4>{}));
  for (auto _ : state) benchmark::DoNotOptimize(lanes.normals());
  state.counters["normals_per_s"] = benchmark::Counter(4.0 * double(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_fill_normals(benchmark::State& state) {
  const bool wide = state.range(0) != 0;
  if (wide && !RandomLanes<4>::has_avx2()) {
    state.SkipWithError("no AVX2 on this processor");
    return;
  }
  constexpr std::size_t block = 128;
  RandomLanes<4> lanes(streams(std::make_index_sequence<4>{}));
  std::vector<double> out(4 * block);
  for (auto _ : state) {
    lanes.fill_normals(out.data(), block, wide);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["normals_per_s"] =
      benchmark::Counter(4.0 * block * double(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_TEMPLATE(BM_normals_scalar, 4);
BENCHMARK_TEMPLATE(BM_normals_lanes, 4);
BENCHMARK_TEMPLATE(BM_normals_scalar, 8);
BENCHMARK_TEMPLATE(BM_normals_lanes, 8);
BENCHMARK(BM_normals_four);
BENCHMARK(BM_fill_normals)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
