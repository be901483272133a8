#include <delaylab/rng.hpp>

#include <cmath>

namespace delaylab {

namespace {
constexpr std::uint64_t splitmix64_step(std::uint64_t& state) noexcept {
  state += 0x9e3779b97f4a7c15ull;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
std::uint64_t mix(std::uint64_t v) noexcept { return splitmix64_step(v); }

// 256-layer ziggurat for exp(−x²/2): R is the base strip's right edge, V the
// area of each layer (Marsaglia & Tsang 2000, Table 1).
constexpr double zig_r = 3.6541528853610088;
constexpr double zig_v = 0.00492867323399;

double pdf(double x) noexcept { return std::exp(-0.5 * x * x); }

detail::ZigguratTables make_tables() noexcept {
  detail::ZigguratTables t{};
  t.x[0] = zig_v / pdf(zig_r);
  t.x[1] = zig_r;
  for (int i = 1; i < 255; ++i) t.x[i + 1] = std::sqrt(-2.0 * std::log(zig_v / t.x[i] + pdf(t.x[i])));
  t.x[256] = 0.0;
  for (int i = 0; i <= 256; ++i) t.f[i] = pdf(t.x[i]);
  for (int i = 0; i < 256; ++i) t.inner[i] = t.x[i + 1] / t.x[i];
  return t;
}
}  // namespace

const detail::ZigguratTables& detail::ziggurat_tables() noexcept {
  static const ZigguratTables tables = make_tables();
  return tables;
}

RandomStream::RandomStream(std::uint64_t key) noexcept : key_(key), tables_(&detail::ziggurat_tables()) {
  std::uint64_t state = key;
  for (auto& s : s_) s = splitmix64_step(state);
}

std::uint64_t RandomStream::derive_key(std::uint64_t seed, std::initializer_list<std::uint64_t> path) noexcept {
  std::uint64_t h = mix(seed);
  for (std::uint64_t p : path) h = mix(h ^ mix(p));
  return h;
}

RandomStream RandomStream::substream(std::uint64_t tag) const noexcept {
  return RandomStream(derive_key(key_, {tag}));
}

double RandomStream::normal_rejected(unsigned layer, double u, double x) noexcept {
  const auto& z = *tables_;
  if (layer == 0) {
    // exact tail beyond R (Marsaglia 1964)
    double a, b;
    do {
      a = -std::log(1.0 - uniform()) / zig_r;
      b = -std::log(1.0 - uniform());
    } while (b + b < a * a);
    return u < 0 ? -(zig_r + a) : zig_r + a;
  }
  // wedge between layer `layer` and `layer + 1`; rejected: draw again
  if (z.f[layer] + uniform() * (z.f[layer + 1] - z.f[layer]) < pdf(x)) return x;
  return normal();
}

}  // namespace delaylab
