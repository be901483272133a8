// K streams in lockstep (random_lanes.hpp): lane k gives exactly what the
// scalar stream k gives, draw for draw and bit for bit, by equality, not
// by statistics; the rare paths of the ziggurat (tail and wedge, which draw
// again from their own lane only) included.
#include <delaylab/random_lanes.hpp>

#include <catch2/catch.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

using delaylab::RandomLanes;
using delaylab::RandomStream;

namespace {

template <std::size_t... k>
std::array<RandomStream, sizeof...(k)> streams(std::uint64_t seed, std::index_sequence<k...>) {
  return {RandomStream(RandomStream::derive_key(seed, {7, k}))...};
}
template <std::size_t K>
std::array<RandomStream, K> streams(std::uint64_t seed) {
  return streams(seed, std::make_index_sequence<K>{});
}

template <std::size_t K>
void check_lanes(std::uint64_t seed) {
  auto scalar = streams<K>(seed);
  RandomLanes<K> lanes(scalar);
  std::array<double, K> d{};
  std::array<std::uint64_t, K> w{};
  long mismatches = 0, beyond_rectangle = 0;
  const auto& z = delaylab::detail::ziggurat_tables();
  for (int draw = 0; draw < 200000; ++draw) {
    switch (draw % 7) {
      case 3:
        lanes.uniform(d.data());
        for (std::size_t k = 0; k < K; ++k) mismatches += std::bit_cast<std::uint64_t>(d[k]) !=
                                                          std::bit_cast<std::uint64_t>(scalar[k].uniform());
        break;
      case 5:
        lanes.next_u64(w.data());
        for (std::size_t k = 0; k < K; ++k) mismatches += w[k] != scalar[k].next_u64();
        break;
      default:
        lanes.normal(d.data());
        for (std::size_t k = 0; k < K; ++k) {
          const double x = scalar[k].normal();
          mismatches += std::bit_cast<std::uint64_t>(d[k]) != std::bit_cast<std::uint64_t>(x);
          beyond_rectangle += std::fabs(x) > z.x[1];  // a tail draw: the rare path ran
        }
    }
  }
  CHECK(mismatches == 0);
  CHECK(beyond_rectangle > 0);
  // where each lane stands is where its stream stands
  for (std::size_t k = 0; k < K; ++k) {
    RandomStream here = lanes.lane(k);
    CHECK(here.key() == scalar[k].key());
    for (int i = 0; i < 100; ++i) CHECK(here.next_u64() == scalar[k].next_u64());
  }
}

}  // namespace

TEST_CASE("random lanes: lane k is scalar stream k, bit for bit, for 2, 4 and 8 lanes") {
  check_lanes<2>(1);
  check_lanes<4>(2);
  check_lanes<8>(3);
}

TEST_CASE("random lanes: a lane whose draw takes the rare path leaves the other lanes in step") {
  // Lanes start from streams that stand at different places: lane 0 has
  // already drawn 1000 normals, so the lanes' rare paths fall on different draws.
  auto scalar = streams<4>(11);
  for (int i = 0; i < 1000; ++i) (void)scalar[0].normal();
  RandomLanes<4> lanes(scalar);
  std::array<double, 4> d{};
  long mismatches = 0;
  for (int draw = 0; draw < 100000; ++draw) {
    lanes.normal(d.data());
    for (std::size_t k = 0; k < 4; ++k) mismatches += d[k] != scalar[k].normal();
  }
  CHECK(mismatches == 0);
}

TEST_CASE("random lanes: normals(), a plugin's lanes' draw, is lane k's scalar stream, rare paths included") {
  auto scalar = streams<delaylab::lane_width>(5);
  for (int i = 0; i < 37; ++i) (void)scalar[2].normal();  // lanes that stand at different places
  RandomLanes<delaylab::lane_width> lanes(scalar);
  long mismatches = 0, rare = 0;
  const auto& z = delaylab::detail::ziggurat_tables();
  for (int draw = 0; draw < 200000; ++draw) {
    const delaylab::LaneDouble x = lanes.normals();
    for (std::size_t k = 0; k < delaylab::lane_width; ++k) {
      const double s = scalar[k].normal();
      mismatches += std::bit_cast<std::uint64_t>(x[k]) != std::bit_cast<std::uint64_t>(s);
      rare += std::fabs(s) > z.x[1];
    }
  }
  CHECK(mismatches == 0);
  CHECK(rare > 0);
}

namespace {
// Whether scalar stream s's next normal takes the rare path (the tail or the
// wedge): what RandomStream::normal() tests, on a copy of s.
bool rare_next(RandomStream s) {
  const auto& z = delaylab::detail::ziggurat_tables();
  const std::uint64_t bits = s.next_u64();
  const double u = static_cast<double>(static_cast<std::int64_t>(bits >> 11) - (std::int64_t{1} << 52)) * 0x1.0p-52;
  return !(std::fabs(u) < z.inner[bits & 0xffu]);
}
}  // namespace

TEST_CASE("random lanes: fill_normals is normals(), bit for bit, on both its loops and for blocks of any size") {
  using delaylab::lane_width;
  for (const bool wide : {false, true}) {
    if (wide && !RandomLanes<lane_width>::has_avx2()) {
      WARN("no AVX2 on this processor: fill_normals' wide loop is not tested");
      continue;
    }
    INFO("wide " << wide);
    auto scalar = streams<lane_width>(wide ? 21 : 22);
    for (int i = 0; i < 11; ++i) (void)scalar[1].normal();  // lanes that stand at different places
    RandomLanes<lane_width> lanes(scalar);
    std::vector<double> out;
    long mismatches = 0, rare = 0, drawn = 0;
    const std::size_t sizes[] = {0, 1, 5, 128, 1000, 3, 4096};
    for (int round = 0; round < 20; ++round) {
      for (const std::size_t count : sizes) {
        out.assign(count * lane_width + 1, -1.0);  // one more: nothing is written past the block
        lanes.fill_normals(out.data(), count, wide);
        for (std::size_t i = 0; i < count; ++i)
          for (std::size_t k = 0; k < lane_width; ++k) {
            rare += rare_next(scalar[k]);
            mismatches += std::bit_cast<std::uint64_t>(out[i * lane_width + k]) !=
                          std::bit_cast<std::uint64_t>(scalar[k].normal());
          }
        CHECK(out.back() == -1.0);
        drawn += static_cast<long>(count);
        // and normals() goes on from where the block ended
        const delaylab::LaneDouble x = lanes.normals();
        for (std::size_t k = 0; k < lane_width; ++k)
          mismatches += std::bit_cast<std::uint64_t>(x[k]) != std::bit_cast<std::uint64_t>(scalar[k].normal());
      }
    }
    CHECK(mismatches == 0);
    CHECK(drawn > 100000);
    CHECK(rare > 1000);  // the rare path ran, in every lane's turn
    for (std::size_t k = 0; k < lane_width; ++k) {
      RandomStream here = lanes.lane(k);
      for (int i = 0; i < 10; ++i) CHECK(here.next_u64() == scalar[k].next_u64());
    }
  }
}

TEST_CASE("lane normals: next() is RandomLanes::normals(), call for call, across its blocks and restarts") {
  using delaylab::lane_width;
  auto from = streams<lane_width>(31);
  delaylab::LaneNormals buffered;
  for (int restart = 0; restart < 3; ++restart) {
    for (auto& s : from) (void)s.normal();  // each restart from streams that stand elsewhere
    buffered.restart(from);
    RandomLanes<lane_width> plain(from);
    long mismatches = 0;
    for (int draw = 0; draw < 1000 + 77 * restart; ++draw) {
      const delaylab::LaneDouble a = buffered.next(), b = plain.normals();
      for (std::size_t k = 0; k < lane_width; ++k)
        mismatches += std::bit_cast<std::uint64_t>(a[k]) != std::bit_cast<std::uint64_t>(b[k]);
    }
    CHECK(mismatches == 0);
  }
}
