// The engine-owned random stream handed to plugins.
//
// Plugins never seed their own generators: every run gets a key derived from
// (experiment seed, grid cell, replicate), and every plugin instance a
// substream of it, so results never depend on thread count or run order, and
// adding a disturbance does not change the plant's noise.
//
// Generator: xoshiro256++ (Blackman & Vigna), state filled by SplitMix64 from
// the 64-bit key. Normal variates: a 256-layer ziggurat (Marsaglia & Tsang,
// 2000) on 64-bit draws (layer from 8 bits, magnitude from 52 bits), with the
// exact exponential tail; about one 64-bit draw per variate.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>

namespace delaylab {

template <std::size_t K>
class RandomLanes;  // K streams in lockstep (random_lanes.hpp)

namespace detail {
// Ziggurat tables, computed once on first use: x[i] layer edges (x[0] the base
// strip's pseudo-width, x[256] = 0), f[i] = exp(−x[i]²/2), and
// inner[i] = x[i+1]/x[i], the part of layer i inside the layer above (no
// division per draw).
struct ZigguratTables {
  double x[257];
  double f[257];
  double inner[256];
};
const ZigguratTables& ziggurat_tables() noexcept;
}  // namespace detail

class RandomStream {
 public:
  explicit RandomStream(std::uint64_t key) noexcept;

  // A key from a seed and a path of indices (cell, replicate, slot, …), by
  // chained SplitMix64 mixing: distinct paths give unrelated streams.
  static std::uint64_t derive_key(std::uint64_t seed, std::initializer_list<std::uint64_t> path) noexcept;

  // An independent stream for a sub-component, identified by `tag`.
  RandomStream substream(std::uint64_t tag) const noexcept;

  std::uint64_t key() const noexcept { return key_; }

  std::uint64_t next_u64() noexcept {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform on [0, 1), 53 bits.
  double uniform() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // Standard normal. The ~1% of draws outside the layer's rectangle go out of
  // line (normal_rejected): what is inlined into a plugin is straight code.
  double normal() noexcept {
    const auto& z = *tables_;
    const std::uint64_t bits = next_u64();
    const unsigned i = static_cast<unsigned>(bits & 0xffu);
    // symmetric value in (−1, 1) from the top 52 bits
    const double u = static_cast<double>(static_cast<std::int64_t>(bits >> 11) - (std::int64_t{1} << 52)) *
                     0x1.0p-52;
    const double x = u * z.x[i];
    if (std::fabs(u) < z.inner[i]) [[likely]] return x;  // inside the rectangle
    return normal_rejected(i, u, x);
  }

  double normal(double mean, double stddev) noexcept { return mean + stddev * normal(); }

 private:
  template <std::size_t K>
  friend class RandomLanes;

  static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  // The rare path: the tail (layer 0) or the wedge test, and a new draw when
  // that rejects x.
  [[gnu::cold]] double normal_rejected(unsigned layer, double u, double x) noexcept;

  std::uint64_t s_[4];
  std::uint64_t key_;
  const detail::ZigguratTables* tables_;
};

}  // namespace delaylab
