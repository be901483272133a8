// K random streams drawn in lockstep: the generator of replicates run in
// SIMD lanes (K replicates of one cell, one lane each).
//
// Lane k continues the RandomStream it was built from, draw for draw: its
// next_u64(), uniform() and normal() give exactly what that stream's would
// have given, bit for bit, so a replicate's numbers do not depend on whether
// it ran alone or in a lane. xoshiro256++'s four state words are held as
// vectors (GCC and Clang vector extensions), so one step advances every
// lane at once; the ziggurat's fast path (about 99% of draws)
// is the same arithmetic per lane as RandomStream::normal(), and a lane
// whose draw falls outside its layer's rectangle takes the scalar rare path
// on its own state, which draws further words from that lane only.
#pragma once

#include <delaylab/lanes.hpp>
#include <delaylab/rng.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#endif

namespace delaylab {

// K streams as K/2 vectors of two 64-bit words each (one SSE2 register):
// the x86-64 baseline every build targets has no wider ones, and wider
// vectors are there taken apart through memory.
template <std::size_t K>
class RandomLanes {
  static_assert(K == 2 || K == 4 || K == 8, "2, 4 or 8 lanes");
  static constexpr std::size_t H = K / 2;  // vectors a state word
  using Pair = std::uint64_t __attribute__((vector_size(16)));

 public:
  RandomLanes() noexcept : tables_(&detail::ziggurat_tables()) {}
  // Lane k continues streams[k] from where it stands.
  explicit RandomLanes(std::span<const RandomStream, K> streams) noexcept : tables_(streams[0].tables_) {
    for (std::size_t k = 0; k < K; ++k) {
      set(k, streams[k]);
      keys_[k] = streams[k].key_;
    }
  }

  // Lane k's stream, where it stands now.
  RandomStream lane(std::size_t k) const noexcept {
    RandomStream s(keys_[k]);
    for (int w = 0; w < 4; ++w) s.s_[w] = s_[w][k / 2][k % 2];
    return s;
  }

  // out[k]: lane k's next 64-bit word (RandomStream::next_u64).
  void next_u64(std::uint64_t* out) noexcept {
    Pair bits[H];
    step(bits);
    for (std::size_t k = 0; k < K; ++k) out[k] = bits[k / 2][k % 2];
  }

  // out[k]: lane k's next uniform on [0, 1) (RandomStream::uniform).
  void uniform(double* out) noexcept {
    Pair bits[H];
    step(bits);
    for (std::size_t k = 0; k < K; ++k) out[k] = static_cast<double>(bits[k / 2][k % 2] >> 11) * 0x1.0p-53;
  }

  // out[k]: lane k's next standard normal (RandomStream::normal).
  void normal(double* out) noexcept {
    const auto& z = *tables_;
    Pair bits[H];
    step(bits);
    for (std::size_t k = 0; k < K; ++k) {
      const std::uint64_t b = bits[k / 2][k % 2];
      const unsigned i = static_cast<unsigned>(b & 0xffu);
      const double u = static_cast<double>(static_cast<std::int64_t>(b >> 11) - (std::int64_t{1} << 52)) * 0x1.0p-52;
      const double x = u * z.x[i];
      if (std::fabs(u) < z.inner[i]) [[likely]] {
        out[k] = x;
      } else {
        out[k] = rejected(k, i, u, x);
      }
    }
  }

  // The same, lane k of the result, for a plugin's lanes: in registers,
  // two lanes a vector, and the rare path only when a lane needs it.
  // RandomStream::normal's u = (v − 2⁵²)·2⁻⁵² (v the draw's top 53 bits)
  // is formed without an integer conversion, which the baseline has only
  // for one lane at a time: with v = h·2⁵² + r, u = (1 + r·2⁻⁵²) − (2 − h),
  // both terms doubles made from bits and their difference exact (Sterbenz),
  // so u is the scalar u, bit for bit (+0 included).
  LaneDouble normals() noexcept
    requires(K == lane_width)
  {
    using Half = LaneDouble::Half;
    const auto& z = *tables_;
    Pair bits[H];
    step(bits);
    Half x[H], u[H];
    bool rare = false;
    for (std::size_t h = 0; h < H; ++h) {
      const Pair v = bits[h] >> 11;
      const Pair one_plus = (v & Pair{(1ull << 52) - 1, (1ull << 52) - 1}) | Pair{0x3ff0000000000000ull, 0x3ff0000000000000ull};
      const Pair two_minus = Pair{0x4000000000000000ull, 0x4000000000000000ull} - (v & Pair{1ull << 52, 1ull << 52});
      u[h] = std::bit_cast<Half>(one_plus) - std::bit_cast<Half>(two_minus);
      const unsigned i0 = static_cast<unsigned>(bits[h][0] & 0xffu), i1 = static_cast<unsigned>(bits[h][1] & 0xffu);
      x[h] = u[h] * Half{z.x[i0], z.x[i1]};
      const Half magnitude = std::bit_cast<Half>(std::bit_cast<Pair>(u[h]) & Pair{~0ull >> 1, ~0ull >> 1});
      const auto inside = magnitude < Half{z.inner[i0], z.inner[i1]};  // each lane all ones or zero
      rare |= !(inside[0] && inside[1]);
    }
    if (rare) [[unlikely]] {
      double out[K];
      for (std::size_t k = 0; k < K; ++k) {
        const unsigned i = static_cast<unsigned>(bits[k / 2][k % 2] & 0xffu);
        const double uk = u[k / 2][k % 2];
        out[k] = std::fabs(uk) < z.inner[i] ? x[k / 2][k % 2] : rejected(k, i, uk, x[k / 2][k % 2]);
      }
      return LaneDouble::load(out);
    }
    return LaneDouble::halves(x[0], x[1]);
  }

  // Lane k's next `count` normals into out[i·K + k], i = 0 … count − 1:
  // what `count` calls of normals() give, bit for bit, in one loop that
  // keeps the streams in registers (a plant's or a disturbance's draws for a
  // block of samples). `wide`: the four lanes in one 256-bit AVX2 vector
  // (the default where the processor has AVX2: asked at run time), else in
  // two of the baseline's; the same numbers either way.
  void fill_normals(double* out, std::size_t count, bool wide = has_avx2()) noexcept
    requires(K == lane_width)
  {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    if (wide) {
      fill_normals_avx2(out, count);
      return;
    }
#else
    (void)wide;  // no wide loop off x86-64
#endif
    for (std::size_t i = 0; i < count; ++i) normals().store(out + i * K);
  }

  // Whether fill_normals can take its AVX2 loop on this processor.
  static bool has_avx2() noexcept {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    return __builtin_cpu_supports("avx2");
#else
    return false;
#endif
  }

 private:
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  // normals() on four lanes a vector: the same integer operations, the same
  // exact difference forming u, the same one product. No sum follows a
  // product, so no fused multiply-add can form; and FMA is not enabled.
  // Written without lambdas or library templates, which would not be
  // compiled for the target.
  [[gnu::target("avx2")]] void fill_normals_avx2(double* out, std::size_t count) noexcept
    requires(K == lane_width)
  {
    using Quad = std::uint64_t __attribute__((vector_size(32)));
    using QuadD = double __attribute__((vector_size(32)));
    static_assert(sizeof s_[0] == sizeof(Quad), "word w of the four lanes is one Quad");
    const auto& z = *tables_;
    Quad s0 = __builtin_bit_cast(Quad, s_[0]), s1 = __builtin_bit_cast(Quad, s_[1]);
    Quad s2 = __builtin_bit_cast(Quad, s_[2]), s3 = __builtin_bit_cast(Quad, s_[3]);
    constexpr std::uint64_t low52 = (1ull << 52) - 1, bit52 = 1ull << 52;
    constexpr std::uint64_t one = 0x3ff0000000000000ull, two = 0x4000000000000000ull;
    for (std::size_t n = 0; n < count; ++n) {
      Quad bits;
      xoshiro_step(s0, s1, s2, s3, bits);  // step(), four lanes at once
      // normals()'s u and x; the layers' table entries loaded one by one
      // (faster here than a gather)
      const Quad v = bits >> 11;
      const QuadD u = __builtin_bit_cast(QuadD, (v & low52) | one) - __builtin_bit_cast(QuadD, two - (v & bit52));
      const std::size_t i0 = bits[0] & 0xffu, i1 = bits[1] & 0xffu, i2 = bits[2] & 0xffu, i3 = bits[3] & 0xffu;
      QuadD x = u * QuadD{z.x[i0], z.x[i1], z.x[i2], z.x[i3]};
      const QuadD magnitude = __builtin_bit_cast(QuadD, __builtin_bit_cast(Quad, u) & (~0ull >> 1));
      const int inside =
          _mm256_movemask_pd(__builtin_bit_cast(__m256d, magnitude < QuadD{z.inner[i0], z.inner[i1], z.inner[i2], z.inner[i3]}));
      if (inside != 0xf) [[unlikely]] {
        const std::size_t layer[K] = {i0, i1, i2, i3};
        for (std::size_t k = 0; k < K; ++k) {
          if (inside >> k & 1) continue;
          // the rare path on lane k's stream alone, as rejected()
          RandomStream& lane = scratch_;
          lane.s_[0] = s0[k], lane.s_[1] = s1[k], lane.s_[2] = s2[k], lane.s_[3] = s3[k];
          x[k] = lane.normal_rejected(static_cast<unsigned>(layer[k]), u[k], x[k]);
          s0[k] = lane.s_[0], s1[k] = lane.s_[1], s2[k] = lane.s_[2], s3[k] = lane.s_[3];
        }
      }
      __builtin_memcpy(out + n * K, &x, sizeof x);
    }
    __builtin_memcpy(s_[0], &s0, sizeof s0), __builtin_memcpy(s_[1], &s1, sizeof s1);
    __builtin_memcpy(s_[2], &s2, sizeof s2), __builtin_memcpy(s_[3], &s3, sizeof s3);
  }
#endif

 private:
  void set(std::size_t k, const RandomStream& s) noexcept {
    for (int w = 0; w < 4; ++w) s_[w][k / 2][k % 2] = s.s_[w];
  }

  // One xoshiro256++ step in every lane (RandomStream::next_u64).
  void step(Pair* result) noexcept {
    for (std::size_t h = 0; h < H; ++h) xoshiro_step(s_[0][h], s_[1][h], s_[2][h], s_[3][h], result[h]);
  }

  // RandomStream::next_u64 on the lanes of V, a vector of state words
  // (two or four lanes); by reference, so that a wider V crosses no call.
  template <class V>
  [[gnu::always_inline]] static void xoshiro_step(V& s0, V& s1, V& s2, V& s3, V& result) noexcept {
    const V sum = s0 + s3;
    result = ((sum << 23) | (sum >> 41)) + s0;
    const V t = s1 << 17;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = (s3 << 45) | (s3 >> 19);
  }

  // The rare path on lane k alone: its state into a scratch stream (made
  // once: a stream built from a key would run SplitMix64 again each time),
  // RandomStream's own rare path (which may draw again from it), its state back.
  [[gnu::cold]] double rejected(std::size_t k, unsigned layer, double u, double x) noexcept {
    for (int w = 0; w < 4; ++w) scratch_.s_[w] = s_[w][k / 2][k % 2];
    const double value = scratch_.normal_rejected(layer, u, x);
    set(k, scratch_);
    return value;
  }

  Pair s_[4][H] = {};  // word w of lanes 2h, 2h + 1 at s_[w][h]
  std::array<std::uint64_t, K> keys_{};
  const detail::ZigguratTables* tables_;
  RandomStream scratch_{0};  // the rare path's: a lane's state, for RandomStream::normal_rejected
};

// A plugin's lane normals drawn ahead, a block at a time
// (RandomLanes::fill_normals), and handed out in order: next() gives what
// RandomLanes::normals() would have, call for call, bit for bit. For a lane
// object whose streams give nothing but normals, one or more a sample (a
// plant's measurement and process noise): its streams then stand up to a
// block ahead of what it has used, which no one sees.
class LaneNormals {
 public:
  void restart(std::span<const RandomStream, lane_width> streams) noexcept {
    rng_ = RandomLanes<lane_width>(streams);
    next_ = block;
  }
  LaneDouble next() noexcept {
    if (next_ == block) [[unlikely]] refill();
    return LaneDouble::load(buffer_.data() + lane_width * next_++);
  }

 private:
  // out of line: the caller's sample then needs no stack frame of its own
  [[gnu::noinline]] void refill() noexcept {
    rng_.fill_normals(buffer_.data(), block);
    next_ = 0;
  }

  static constexpr std::size_t block = 128;  // 4 KiB of draws
  RandomLanes<lane_width> rng_;
  std::array<double, block * lane_width> buffer_{};
  std::size_t next_ = block;
};

}  // namespace delaylab
