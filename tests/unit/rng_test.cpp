// The engine-owned random stream: determinism, independence of derived
// streams, and the ziggurat normal's distribution.
#include <delaylab/rng.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

using delaylab::RandomStream;

TEST_CASE("same key, same sequence, and different keys, different sequences") {
  RandomStream a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    CHECK(x == b.next_u64());
    CHECK(x != c.next_u64());
  }
}

TEST_CASE("derived keys differ for every path and are stable") {
  std::set<std::uint64_t> keys;
  for (std::uint64_t cell = 0; cell < 50; ++cell)
    for (std::uint64_t rep = 0; rep < 50; ++rep) keys.insert(RandomStream::derive_key(1, {cell, rep}));
  CHECK(keys.size() == 2500);
  CHECK(RandomStream::derive_key(1, {2, 3}) == RandomStream::derive_key(1, {2, 3}));
  CHECK(RandomStream::derive_key(1, {2, 3}) != RandomStream::derive_key(1, {3, 2}));
  CHECK(RandomStream(7).substream(0).next_u64() != RandomStream(7).substream(1).next_u64());
}

TEST_CASE("uniform is in the interval from 0 to 1 (1 excluded) with mean 1/2") {
  RandomStream r(3);
  double s = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    s += u;
  }
  CHECK(s / n == Approx(0.5).margin(0.005));
}

TEST_CASE("ziggurat normal: moments, tails and Kolmogorov-Smirnov") {
  RandomStream r(2024);
  const int n = 400000;
  std::vector<double> x(n);
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  int beyond3 = 0, beyond4 = 0;
  for (auto& v : x) {
    v = r.normal();
    m1 += v;
    m2 += v * v;
    m3 += v * v * v;
    m4 += v * v * v * v;
    beyond3 += std::fabs(v) > 3.0;
    beyond4 += std::fabs(v) > 3.6541528853610088;  // the tail beyond the base strip
  }
  m1 /= n, m2 /= n, m3 /= n, m4 /= n;
  // standard errors: mean 1/sqrt(n) = 0.0016, var sqrt(2/n) = 0.0022, kurtosis ~ sqrt(96/n) = 0.015
  CHECK(std::fabs(m1) < 0.008);
  CHECK(m2 == Approx(1.0).margin(0.011));
  CHECK(std::fabs(m3) < 0.03);
  CHECK(m4 == Approx(3.0).margin(0.08));
  // P(|x| > 3) = 0.0027, P(|x| > R) = 2.58e-4
  CHECK(beyond3 == Approx(0.0026998 * n).epsilon(0.1));
  CHECK(beyond4 == Approx(2.5818e-4 * n).epsilon(0.25));
  std::sort(x.begin(), x.end());
  double ks = 0.0;
  for (int i = 0; i < n; ++i) {
    const double cdf = 0.5 * std::erfc(-x[static_cast<std::size_t>(i)] / std::sqrt(2.0));
    ks = std::max({ks, std::fabs(cdf - double(i) / n), std::fabs(cdf - double(i + 1) / n)});
  }
  CHECK(ks < 1.63 / std::sqrt(double(n)));  // 1% critical value
}

TEST_CASE("normal with mean and standard deviation") {
  RandomStream r(9);
  double s = 0, s2 = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double v = r.normal(2.0, 0.5);
    s += v;
    s2 += v * v;
  }
  const double mean = s / n;
  CHECK(mean == Approx(2.0).margin(0.01));
  CHECK(s2 / n - mean * mean == Approx(0.25).margin(0.005));
}
