// The coloured and drifting disturbances (random_walk, ar1, arma, drift):
// each realization reproduces its plugin's values from the same unit-variance
// draws; ar1 is arma with A = 1 − φq⁻¹; a stationary start is stationary at
// the first sample (variance and lag-one correlation over many streams); a
// drift starts anywhere in its window, and nowhere else.
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <set>

using namespace delaylab;
using namespace delaylab::test;

namespace {

// The disturbance of an experiment's first [[disturbance]] section.
Experiment with_disturbance(const std::string& body, long samples = 300) {
  return resolve(experiment(first_order_plant, "plugin = \"smith\"\n", pi_controller,
                            "[[disturbance]]\n" + body, samples));
}

std::vector<double> values(const Experiment& e, std::uint64_t key, long samples) {
  const RandomStream rng(key);
  auto d = PluginRegistry::create<Disturbance>(*e.disturbances[0].entry,
                                               BuildContext{e.disturbances[0].params, nullptr, rng, e.samples});
  std::vector<double> out(static_cast<std::size_t>(samples));
  // in blocks of unequal length, as the engine asks for them
  std::size_t done = 0;
  for (std::size_t len : {7u, 1u, 100u}) {
    const std::size_t n = std::min(len, out.size() - done);
    d->values(static_cast<long>(done), std::span<double>(out.data() + done, n));
    done += n;
  }
  d->values(static_cast<long>(done), std::span<double>(out.data() + done, out.size() - done));
  return out;
}

// The realization run on the draws the plugin makes from the same stream.
std::vector<double> realized(const Experiment& e, std::uint64_t key, long samples) {
  const LinearRealization& r = e.disturbances[0].linearity->realization();
  RandomStream rng(key);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(r.states()), n(r.noises.size());
  std::vector<double> out;
  for (long t = 0; t < samples; ++t) {
    for (Eigen::Index i = 0; i < n.size(); ++i) n(i) = rng.normal();
    out.push_back((r.C * x + r.D * n)(0));
    x = r.A * x + r.B * n;
  }
  return out;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

}  // namespace

TEST_CASE("each coloured disturbance's realization reproduces its values, draw for draw") {
  for (const std::string body : {"plugin = \"random_walk\"\nvariance = 0.01\n",
                                 "plugin = \"ar1\"\nphi = 0.8\nvariance = 0.5\nstart = \"rest\"\n",
                                 "plugin = \"arma\"\na = [-1.5, 0.7]\nc = [0.4, 0.2, -0.1]\nnoise_variance = 0.3\nstart = \"rest\"\n",
                                 "plugin = \"arma\"\na = [-1.0]\nnoise_variance = 0.3\nstart = \"rest\"\n"}) {
    INFO(body);
    const Experiment e = with_disturbance(body);
    REQUIRE(e.disturbances[0].linearity->is_linear());
    const auto v = values(e, 42, 300), r = realized(e, 42, 300);
    double worst = 0.0;
    for (std::size_t t = 0; t < v.size(); ++t) worst = std::max(worst, std::fabs(v[t] - r[t]) / std::max(1.0, std::fabs(r[t])));
    CHECK(worst < 1e-12);
  }
}

TEST_CASE("ar1 is arma with A = 1 − φ q⁻¹ and σ² = variance (1 − φ²)") {
  for (const char* start : {"rest", "stationary"}) {
    const Experiment ar1 = with_disturbance("plugin = \"ar1\"\nphi = 0.9\nvariance = 0.25\nstart = \"" + std::string(start) + "\"\n");
    const Experiment arma = with_disturbance("plugin = \"arma\"\na = [-0.9]\nnoise_variance = " +
                                             format_value(ParamValue(0.25 * (1.0 - 0.81))) + "\nstart = \"" + start + "\"\n");
    const auto x = values(ar1, 7, 200), y = values(arma, 7, 200);
    for (std::size_t t = 0; t < x.size(); ++t) CHECK(std::fabs(x[t] - y[t]) < 1e-12);
  }
}

TEST_CASE("a stationary start is stationary from the first sample") {
  // 4000 streams: the sample variance of ξ(0) has a relative deviation of √(2/4000) ≈ 2.2%
  const int runs = 4000;
  struct Case {
    std::string body;
    double variance, lag1;  // of the stationary process
  };
  // ARMA(1,1) ξ = (1 + c q⁻¹)/(1 − φ q⁻¹) σ e: var = σ²(1 + 2cφ + c²)/(1 − φ²), ρ1 = (1 + cφ)(φ + c)/(1 + 2cφ + c²)
  const double phi = 0.7, c = 0.5, s2 = 0.2;
  const std::vector<Case> cases = {
      {"plugin = \"ar1\"\nphi = 0.95\nvariance = 2.0\n", 2.0, 0.95},
      {"plugin = \"arma\"\na = [-0.7]\nc = [0.5]\nnoise_variance = 0.2\n", s2 * (1 + 2 * c * phi + c * c) / (1 - phi * phi),
       (1 + c * phi) * (phi + c) / (1 + 2 * c * phi + c * c)},
  };
  for (const auto& cs : cases) {
    INFO(cs.body);
    const Experiment e = with_disturbance(cs.body);
    std::vector<double> x0, x1;
    for (int k = 0; k < runs; ++k) {
      const auto v = values(e, RandomStream::derive_key(5, {std::uint64_t(k)}), 2);
      x0.push_back(v[0]);
      x1.push_back(v[1]);
    }
    double v0 = 0, v1 = 0, c01 = 0;
    const double m0 = mean(x0), m1 = mean(x1);
    for (int k = 0; k < runs; ++k) {
      v0 += (x0[k] - m0) * (x0[k] - m0);
      v1 += (x1[k] - m1) * (x1[k] - m1);
      c01 += (x0[k] - m0) * (x1[k] - m1);
    }
    v0 /= runs - 1, v1 /= runs - 1, c01 /= runs - 1;
    CHECK(v0 == Approx(cs.variance).epsilon(0.1));
    CHECK(v1 == Approx(cs.variance).epsilon(0.1));
    CHECK(c01 / std::sqrt(v0 * v1) == Approx(cs.lag1).margin(0.05));
  }
  // and from rest the first sample has only the innovation's variance
  const Experiment rest = with_disturbance("plugin = \"ar1\"\nphi = 0.95\nvariance = 2.0\nstart = \"rest\"\n");
  std::vector<double> x0;
  for (int k = 0; k < runs; ++k) x0.push_back(values(rest, RandomStream::derive_key(5, {std::uint64_t(k)}), 1)[0]);
  double v0 = 0;
  for (double x : x0) v0 += x * x;
  CHECK(v0 / runs == Approx(2.0 * (1 - 0.95 * 0.95)).epsilon(0.1));
}

TEST_CASE("a random walk's variance grows by its increments' variance each sample") {
  const Experiment e = with_disturbance("plugin = \"random_walk\"\nvariance = 0.04\n");
  const int runs = 4000;
  double v9 = 0;
  for (int k = 0; k < runs; ++k) {
    const double x = values(e, RandomStream::derive_key(9, {std::uint64_t(k)}), 10)[9];
    v9 += x * x;
  }
  CHECK(v9 / runs == Approx(10 * 0.04).epsilon(0.1));
}

TEST_CASE("a drift starts at a random sample of its window, ramps, and holds") {
  const Experiment e = with_disturbance("plugin = \"drift\"\nslope = 0.5\nearliest = 20\nlatest = 29\nduration = 4\n", 100);
  std::set<long> onsets;
  for (int k = 0; k < 400; ++k) {
    const auto v = values(e, RandomStream::derive_key(3, {std::uint64_t(k)}), 100);
    long onset = 0;
    while (onset < 100 && v[static_cast<std::size_t>(onset)] == 0.0) ++onset;
    // ξ(onset) = 0 too: the ramp is 0.5 (t − t0) from t0
    --onset;
    onsets.insert(onset);
    for (long t = 0; t < 100; ++t) {
      const double want = t < onset ? 0.0 : 0.5 * static_cast<double>(std::min(t - onset, 4L));
      CHECK(v[static_cast<std::size_t>(t)] == want);
    }
  }
  CHECK(onsets == std::set<long>{20, 21, 22, 23, 24, 25, 26, 27, 28, 29});
  CHECK_FALSE(e.disturbances[0].linearity->is_linear());
  CHECK_THROWS_AS(with_disturbance("plugin = \"drift\"\nearliest = 20\nlatest = 10\n"), ConfigError);
}

TEST_CASE("a process that is not stationary has no stationary start") {
  CHECK_THROWS_WITH(with_disturbance("plugin = \"arma\"\na = [-1.0]\n"), Catch::Contains("disturbance[0].a") &&
                                                                           Catch::Contains("start = \"rest\""));
  CHECK_THROWS_WITH(with_disturbance("plugin = \"ar1\"\nphi = 1.0\n"), Catch::Contains("disturbance[0].phi"));
}
