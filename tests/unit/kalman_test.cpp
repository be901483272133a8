// Kalman filter (Eqs. 8-12): dense vs structured, long-run covariance
// health, convergence to the steady state, and operation counts.
#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>
#include <delaylab/spectrum.hpp>

#include "paper_models.hpp"

#include <catch2/catch.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

// Noisy input/output data from the state space itself (u: random steps).
struct Data {
  std::vector<double> u, y;
};
Data simulate(const StateSpace& ss, const KalmanNoise& noise, int samples, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> w(0.0, std::sqrt(noise.rw)), v(0.0, std::sqrt(noise.rv));
  std::uniform_real_distribution<double> level(-1.0, 1.0);
  Data data;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(ss.size());
  double u = 0.0;
  for (int t = 0; t < samples; ++t) {
    if (t % 20 == 0) u = level(rng);
    data.y.push_back(ss.theta.dot(x) + v(rng));
    data.u.push_back(u);
    x = (ss.phi * x + ss.lambda * u + ss.gamma * w(rng)).eval();
  }
  return data;
}

double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, a.cwiseAbs().maxCoeff());
}

}  // namespace

TEST_CASE("dense and structured time-varying filters agree over 10⁴ noisy samples") {
  // The paper's plants take the structured kernels' short paths (Eq. 7 with
  // all aᵢ ≠ 0, N ≤ 8); a zero a1 and a long delay take the general ones.
  std::vector<StateSpace> models = paper_state_spaces();
  models.push_back(augmented_state_space(ArxModel{{0.0, -0.5}, {1.0, 0.3}, 3, 1.0}));
  models.push_back(augmented_state_space(first_order(10)));
  for (const StateSpace& ss : models) {
    for (double ratio : {1e-2, 1.0}) {
      const KalmanNoise noise{0.001, 0.001 / ratio};
      const Data data = simulate(ss, noise, 10000, 7);
      KalmanFilter dense(ss, noise, Implementation::dense);
      KalmanFilter structured(ss, noise, Implementation::structured);
      double worst_x = 0.0, worst_p = 0.0, worst_m = 0.0, worst_l = 0.0;
      for (std::size_t t = 0; t < data.y.size(); ++t) {
        dense.measurement_update(data.y[t]);
        structured.measurement_update(data.y[t]);
        worst_x = std::max(worst_x, rel(dense.x_hat(), structured.x_hat()));
        worst_p = std::max(worst_p, rel(dense.P(), structured.P()));
        worst_l = std::max(worst_l, rel(dense.gain(), structured.gain()));
        dense.time_update(data.u[t]);
        structured.time_update(data.u[t]);
        worst_x = std::max(worst_x, rel(dense.x_bar(), structured.x_bar()));
        worst_m = std::max(worst_m, rel(dense.M(), structured.M()));
      }
      CAPTURE(ss.offset, ss.n, ratio);
      CHECK(worst_x < 1e-12);
      CHECK(worst_p < 1e-12);
      CHECK(worst_m < 1e-12);
      CHECK(worst_l < 1e-12);
      // The estimate tracks something: the filter is not trivially zero.
      CHECK(dense.x_hat().norm() > 1e-3);
    }
  }
}

TEST_CASE("dense and structured agree for irregular call sequences (repeated updates, reset)") {
  for (const StateSpace& ss : paper_state_spaces()) {
    const KalmanNoise noise{0.01, 0.1};
    KalmanFilter dense(ss, noise, Implementation::dense);
    KalmanFilter structured(ss, noise, Implementation::structured);
    const char* script = "mtmmttmtrmtmtmmtt";  // m: measurement, t: time update, r: reset
    double worst = 0.0;
    int step = 0;
    for (const char* c = script; *c != '\0'; ++c, ++step) {
      for (KalmanFilter* f : {&dense, &structured}) {
        if (*c == 'm') f->measurement_update(0.1 * step);
        if (*c == 't') f->time_update(-0.05 * step);
        if (*c == 'r') f->reset();
      }
      worst = std::max({worst, rel(dense.P(), structured.P()), rel(dense.M(), structured.M()),
                        rel(dense.x_hat(), structured.x_hat()), rel(dense.x_bar(), structured.x_bar())});
    }
    CAPTURE(ss.offset, ss.n);
    CHECK(worst < 1e-13);
  }
}

TEST_CASE("dense and structured steady-state filters agree over 10⁴ noisy samples") {
  for (const StateSpace& ss : paper_state_spaces()) {
    const KalmanNoise noise{0.001, 0.1};
    const Data data = simulate(ss, noise, 10000, 11);
    SteadyStateKalmanFilter dense(ss, noise, Implementation::dense);
    SteadyStateKalmanFilter structured(ss, noise, Implementation::structured);
    REQUIRE(rel(dense.gain(), structured.gain()) == 0.0);
    double worst = 0.0;
    for (std::size_t t = 0; t < data.y.size(); ++t) {
      dense.measurement_update(data.y[t]);
      structured.measurement_update(data.y[t]);
      worst = std::max(worst, rel(dense.x_hat(), structured.x_hat()));
      dense.time_update(data.u[t]);
      structured.time_update(data.u[t]);
      worst = std::max(worst, rel(dense.x_bar(), structured.x_bar()));
    }
    CAPTURE(ss.offset, ss.n);
    CHECK(worst < 1e-12);
  }
}

TEST_CASE("the time-varying filter converges to the steady-state filter") {
  for (const StateSpace& ss : paper_state_spaces()) {
    const KalmanNoise noise{0.001, 0.1};
    const Data data = simulate(ss, noise, 4000, 3);
    KalmanFilter tv(ss, noise);
    SteadyStateKalmanFilter steady(ss, noise);
    const SteadyStateSolution sol = solve_filter_riccati(ss, noise);
    for (std::size_t t = 0; t < data.y.size(); ++t) {
      tv.measurement_update(data.y[t]);
      steady.measurement_update(data.y[t]);
      tv.time_update(data.u[t]);
      steady.time_update(data.u[t]);
    }
    CAPTURE(ss.offset, ss.n);
    CHECK(rel(tv.gain(), sol.L) < 1e-9);
    CHECK(rel(tv.P(), sol.P) < 1e-9);
    // Same gains ⇒ the two estimates have forgotten their different starts.
    CHECK(rel(tv.x_bar(), steady.x_bar()) < 1e-6);
  }
}

TEST_CASE("the covariance stays symmetric and positive semidefinite over 10⁶ steps") {
  for (const StateSpace& ss : {augmented_state_space(first_order()), disturbance_augmented_state_space(first_order())}) {
    for (double ratio : {1e-6, 1e3}) {
      const KalmanNoise noise{ratio * 0.1, 0.1};
      KalmanFilter kf(ss, noise, Implementation::structured);
      double worst_asym = 0.0, worst_eig = 0.0;
      for (int t = 0; t < 1'000'000; ++t) {
        kf.measurement_update(0.0);
        kf.time_update(0.0);
        if (t % 100'000 == 99'999) {
          for (const Eigen::MatrixXd* m : {&kf.P(), &kf.M()}) {
            worst_asym = std::max(worst_asym, ((*m) - m->transpose()).norm());
            const double min_eig = symmetric_eigenvalues(*m)(0);
            worst_eig = std::min(worst_eig, min_eig / m->norm());
          }
        }
      }
      CAPTURE(ss.offset, ratio);
      CHECK(worst_asym == 0.0);
      CHECK(worst_eig >= -1e-12);
      CHECK(kf.P().allFinite());
    }
  }
}

TEST_CASE("the scalar filter (n = 1, d = 0) follows the hand recursion") {
  const double a1 = -0.8, b1 = 0.5, rw = 0.2, rv = 0.5, phi = -a1;
  const StateSpace ss = augmented_state_space({{a1}, {b1}, 0, 1.0});
  for (Implementation impl : {Implementation::dense, Implementation::structured}) {
    KalmanFilter kf(ss, {rw, rv}, impl);
    double m = 1.0, xbar = 0.0;
    const double ys[] = {0.3, -0.1, 0.7, 1.2, 0.4}, us[] = {1.0, 0.0, -1.0, 0.5, 2.0};
    for (int t = 0; t < 5; ++t) {
      const double l = m / (m + rv);                   // Eq. 8
      const double xhat = xbar + l * (ys[t] - xbar);  // Eq. 9
      const double p = m - l * m;                      // Eq. 10
      kf.measurement_update(ys[t]);
      CHECK(kf.gain()(0) == Approx(l).epsilon(1e-14));
      CHECK(kf.x_hat()(0) == Approx(xhat).epsilon(1e-14));
      CHECK(kf.P()(0, 0) == Approx(p).epsilon(1e-14));
      xbar = phi * xhat + b1 * us[t];  // Eq. 11
      m = phi * p * phi + rw;          // Eq. 12
      kf.time_update(us[t]);
      CHECK(kf.x_bar()(0) == Approx(xbar).epsilon(1e-14));
      CHECK(kf.M()(0, 0) == Approx(m).epsilon(1e-14));
    }
  }
}

TEST_CASE("M(0), reset and the prediction states") {
  const StateSpace ss = augmented_state_space(first_order());
  KalmanFilter kf(ss, {0.001, 0.1});
  CHECK(kf.M() == Eigen::MatrixXd::Identity(4, 4));  // convention 9
  kf.measurement_update(1.0);
  kf.time_update(0.5);
  CHECK(kf.x_bar().norm() > 0.0);
  kf.reset();
  CHECK(kf.x_bar().norm() == 0.0);
  CHECK(kf.M() == Eigen::MatrixXd::Identity(4, 4));
  const Eigen::MatrixXd m0 = 2.0 * Eigen::MatrixXd::Identity(4, 4);
  KalmanFilter kf2(ss, {0.001, 0.1}, m0);
  CHECK(kf2.M() == m0);
  CHECK_THROWS_AS(KalmanFilter(ss, {0.001, 0.1}, Eigen::MatrixXd::Identity(3, 3)), ParamError);
  CHECK_THROWS_AS(KalmanFilter(ss, {0.001, 0.0}), ParamError);
  CHECK_THROWS_AS(KalmanFilter(ss, {-1.0, 0.1}), ParamError);
  // Structured needs Θ to select one state; dense takes any Θ.
  StateSpace odd = ss;
  odd.theta(0) = 0.5;
  CHECK_THROWS_AS(KalmanFilter(odd, {0.001, 0.1}, Implementation::structured), Error);
  CHECK_NOTHROW(KalmanFilter(odd, {0.001, 0.1}, Implementation::dense));
  // The steady-state filter from a given gain.
  const Eigen::VectorXd L = solve_filter_riccati(ss, {0.001, 0.1}).L;
  SteadyStateKalmanFilter a(ss, KalmanNoise{0.001, 0.1});
  SteadyStateKalmanFilter b = SteadyStateKalmanFilter::from_gain(ss, L, Implementation::dense);
  CHECK(a.gain() == b.gain());
  a.measurement_update(1.0);
  b.measurement_update(1.0);
  CHECK((a.x_hat() - L).norm() == 0.0);  // x̄(0) = 0: x̂ = L y
  CHECK((b.x_hat() - L).norm() == 0.0);
  CHECK_THROWS_AS(SteadyStateKalmanFilter::from_gain(ss, Eigen::VectorXd::Ones(3)), ParamError);
}

TEST_CASE("multiplication counts for n = 1, d = 3 (paper: 208 direct, 12 simplified)") {
  const StateSpace ss = augmented_state_space(first_order());
  const MultiplicationCount dense_tv = count_multiplications(ss, Implementation::dense, KalmanMode::time_varying);
  const MultiplicationCount dense_ss = count_multiplications(ss, Implementation::dense, KalmanMode::steady_state);
  const MultiplicationCount str_tv = count_multiplications(ss, Implementation::structured, KalmanMode::time_varying);
  const MultiplicationCount str_ss = count_multiplications(ss, Implementation::structured, KalmanMode::steady_state);
  // Dense Eqs. 8-12 with N = 4: M Θᵀ 16, Θ(MΘᵀ) 4, Θ x̄ 4, L·innovation 4,
  // Θ M 16, L (Θ M) 16, Φ x̂ 16, Λ u 4, (Φ P) Φᵀ 128 → 2N³ + 4N² + 4N = 208,
  // the paper's number, plus the N = 4 divisions of Eq. 8.
  CHECK(dense_tv.multiplications == 208);
  CHECK(dense_tv.divisions == 4);
  // Steady state, dense: Θ x̄ 4, L·innovation 4, Φ x̂ 16, Λ u 4.
  CHECK(dense_ss.multiplications == 28);
  // Structured time-varying: L = M e_m / s 4, x̂ 4, P lower triangle 10,
  // Φ x̂ 1 (a1), Λ u 1 (b1), W = PΦᵀ companion column 4, M = ΦW lower 1.
  CHECK(str_tv.multiplications == 25);
  CHECK(str_tv.divisions == 1);
  // Structured steady state: L·innovation 4, a1 x̂1 1, b1 u 1. The paper's 12
  // is between our 6 (steady state) and 25 (time-varying); see kalman.hpp.
  CHECK(str_ss.multiplications == 6);
  CHECK(str_ss.divisions == 0);
  const StateSpace mk = disturbance_augmented_state_space(first_order());
  const MultiplicationCount mk_tv = count_multiplications(mk, Implementation::structured, KalmanMode::time_varying);
  const MultiplicationCount mk_ss = count_multiplications(mk, Implementation::structured, KalmanMode::steady_state);
  const MultiplicationCount mk_dense = count_multiplications(mk, Implementation::dense, KalmanMode::time_varying);
  CHECK(mk_dense.multiplications == 2 * 125 + 4 * 25 + 4 * 5);  // N = 5
  CHECK(mk_tv.multiplications < mk_dense.multiplications / 5);
  CHECK(mk_ss.multiplications == 5 + 3);  // L·innovation 5; x_p→x1 is a shift (γ1 = 1); a1 x̂, b1 u... + x_p self-loop
  WARN("MKFP n=1,d=3 (N=5): dense TV " << mk_dense.multiplications << ", structured TV " << mk_tv.multiplications
                                       << " (+" << mk_tv.divisions << " div), structured SS "
                                       << mk_ss.multiplications);
  WARN("n=1,d=3 multiplications: dense TV " << dense_tv.multiplications << " (+" << dense_tv.divisions
                                            << " div), dense SS " << dense_ss.multiplications << ", structured TV "
                                            << str_tv.multiplications << " (+" << str_tv.divisions
                                            << " div), structured SS " << str_ss.multiplications);
}

TEST_CASE("operation counts scale as O(N³)/O(N²) dense and O(N²)/O(N) structured") {
  for (int d : {1, 3, 10, 30}) {
    for (const ArxModel& base : {first_order(), second_order()}) {
      ArxModel model = base;
      model.delay = d;
      const StateSpace ss = augmented_state_space(model);
      const long N = ss.size(), n = model.order();
      CAPTURE(d, n);
      CHECK(count_multiplications(ss, Implementation::dense, KalmanMode::time_varying).multiplications ==
            2 * N * N * N + 4 * N * N + 4 * N);
      CHECK(count_multiplications(ss, Implementation::dense, KalmanMode::steady_state).multiplications ==
            N * N + 3 * N);
      // N (L·innovation) + n (companion) + n (Λ1, when all b ≠ 0).
      CHECK(count_multiplications(ss, Implementation::structured, KalmanMode::steady_state).multiplications ==
            N + 2 * n);
      // N (gain) + N (x̂) + N(N+1)/2 (P) + 2n (Φx̂, Λu) + nN (W) + n(n+1)/2 (ΦW).
      CHECK(count_multiplications(ss, Implementation::structured, KalmanMode::time_varying).multiplications ==
            2 * N + N * (N + 1) / 2 + 2 * n + n * N + n * (n + 1) / 2);
    }
  }
}

// Lanes (<delaylab/lanes.hpp>): lane k is the scalar filter on lane k's data,
// bit for bit, run after run, the time-varying gains computed once and kept,
// settled or not, and past the kept steps.
TEST_CASE("filter lanes give each lane the scalar filter's x̂ bit for bit, the gains kept, settled and past the kept steps") {
  std::vector<StateSpace> models = paper_state_spaces();
  models.push_back(augmented_state_space(ArxModel{{0.0, -0.5}, {1.0, 0.3}, 3, 1.0}));  // the general time update
  models.push_back(augmented_state_space(first_order(10)));                            // N > 8: no static size
  int settled = 0;
  for (const StateSpace& ss : models)
    for (const std::size_t kept : {SIZE_MAX, std::size_t{0}, std::size_t{7}}) {
      const KalmanNoise noise{0.001, 0.1};
      KalmanFilter scalar(ss, noise, Implementation::structured);
      KalmanFilterLanes lanes(scalar, kept);
      const int n = static_cast<int>(ss.size());
      long mismatches = 0;
      // three runs of different lengths, with data of their own in every lane
      for (const int samples : {3000, 200, 3500}) {
        std::array<Data, lane_width> data;
        for (std::size_t k = 0; k < lane_width; ++k)
          data[k] = simulate(ss, noise, samples, static_cast<unsigned>(11 * samples + k));
        std::array<KalmanFilter, lane_width> alone{scalar, scalar, scalar, scalar};
        lanes.reset();
        for (auto& f : alone) f.reset();
        for (int t = 0; t < samples; ++t) {
          const auto at = static_cast<std::size_t>(t);
          lanes.measurement_update(LaneDouble::of(data[0].y[at], data[1].y[at], data[2].y[at], data[3].y[at]));
          for (std::size_t k = 0; k < lane_width; ++k) alone[k].measurement_update(data[k].y[at]);
          for (int i = 0; i < n; ++i)
            for (std::size_t k = 0; k < lane_width; ++k)
              mismatches += std::bit_cast<std::uint64_t>(lanes.x_hat()[i][k]) !=
                            std::bit_cast<std::uint64_t>(alone[k].x_hat()(i));
          lanes.time_update(LaneDouble::of(data[0].u[at], data[1].u[at], data[2].u[at], data[3].u[at]));
          for (std::size_t k = 0; k < lane_width; ++k) alone[k].time_update(data[k].u[at]);
        }
      }
      CAPTURE(ss.n, ss.offset, kept, lanes.gains_kept(), lanes.gains_settled());
      CHECK(mismatches == 0);
      CHECK(lanes.gains_kept() <= kept);
      if (kept == 0) CHECK(lanes.gains_kept() == 0);
      // gains that settle are kept up to there; the others up to the longest run so far
      if (kept == SIZE_MAX) CHECK(lanes.gains_kept() == (lanes.gains_settled() ? lanes.gains_kept() : 3500));
      settled += lanes.gains_settled();
    }
  CHECK(settled > 0);  // the first-order plant's KFP (Fig. 4's) settles at step 149
}
