// Innovation-model filter G_F (Eqs. 14-15, 26, 30).
#include <delaylab/innovation.hpp>
#include <delaylab/kalman.hpp>
#include <delaylab/errors.hpp>
#include <delaylab/model.hpp>
#include <delaylab/spectrum.hpp>

#include "paper_models.hpp"

#include <catch2/catch.hpp>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

// e_kᵀ (I − Φ̄ q⁻¹)⁻¹ L evaluated directly.
std::complex<double> state_space_gf(const StateSpace& ss, const Eigen::VectorXd& L, std::complex<double> q_inv) {
  const Eigen::MatrixXcd phi_bar = (ss.phi - L * (ss.theta * ss.phi)).cast<std::complex<double>>();
  const Eigen::MatrixXcd lhs = Eigen::MatrixXcd::Identity(ss.size(), ss.size()) - phi_bar * q_inv;
  const Eigen::VectorXcd z = lhs.partialPivLu().solve(L.cast<std::complex<double>>());
  return z(ss.prediction_index(ss.d));
}

}  // namespace

TEST_CASE("scalar filter n = 1, d = 0: G_F = L / (1 − (1 − L) φ q⁻¹)") {
  const double a1 = -0.9321, phi = -a1;
  const StateSpace ss = augmented_state_space({{a1}, {-0.1717}, 0, 1.0});
  const double l = solve_filter_riccati(ss, {0.01, 1.0}).L(0);
  const FilterTransferFunction tf = innovation_filter(ss, KalmanNoise{0.01, 1.0});
  REQUIRE(tf.num.size() == 1);
  REQUIRE(tf.den.size() == 2);
  CHECK(tf.num[0] == Approx(l).epsilon(1e-14));
  CHECK(tf.den[0] == 1.0);
  CHECK(tf.den[1] == Approx(-(1.0 - l) * phi).epsilon(1e-14));
  REQUIRE(tf.poles.size() == 1);
  CHECK(tf.poles[0].real() == Approx((1.0 - l) * phi).epsilon(1e-14));
  CHECK(tf.dc_gain() == Approx(l / (1.0 - (1.0 - l) * phi)).epsilon(1e-14));
}

TEST_CASE("n = 1, d = 1 with an arbitrary gain: G_F = l1 / (1 − (φ − l1) q⁻¹)") {
  // Φ̄ = Φ − LΘΦ = [φ − l1, 0; 1 − l2, 0] and ŷ(t+1|t) = x̂1.
  const double phi = 0.9, l1 = 0.3, l2 = 0.6;
  const StateSpace ss = augmented_state_space({{-phi}, {1.0}, 1, 1.0});
  const FilterTransferFunction tf = innovation_filter(ss, Eigen::Vector2d(l1, l2));
  REQUIRE(tf.num.size() == 1);
  REQUIRE(tf.den.size() == 2);
  CHECK(tf.num[0] == Approx(l1).epsilon(1e-15));
  CHECK(tf.den[1] == Approx(-(phi - l1)).epsilon(1e-15));
}

TEST_CASE("num/den reproduce the impulse response and frequency response of e_kᵀ(I − Φ̄q⁻¹)⁻¹L") {
  for (int d : {0, 3, 10, 30}) {
    for (const StateSpace& ss : paper_state_spaces(d)) {
      const Eigen::VectorXd L = solve_filter_riccati(ss, {0.01, 1.0}).L;
      const FilterTransferFunction tf = innovation_filter(ss, L);
      CAPTURE(d, ss.offset, ss.n);
      CHECK(tf.den[0] == 1.0);
      // Beyond the N samples used to build num: a real check of den.
      const int count = 3 * ss.size() + 20;
      const std::vector<double> h = tf.impulse_response(count);
      const Eigen::MatrixXd phi_bar = ss.phi - L * (ss.theta * ss.phi);
      Eigen::VectorXd v = L;
      double worst = 0.0;
      for (int j = 0; j < count; ++j) {
        worst = std::max(worst, std::abs(h[static_cast<std::size_t>(j)] - v(ss.prediction_index(ss.d))));
        v = (phi_bar * v).eval();
      }
      CHECK(worst < 1e-10);
      for (double w : {0.0, 0.01, 0.3, 1.0, 3.0}) {
        const std::complex<double> a = tf.frequency_response(w), b = state_space_gf(ss, L, std::polar(1.0, -w));
        CHECK(std::abs(a - b) < 1e-9 * std::max(1.0, std::abs(b)));
      }
    }
  }
}

TEST_CASE("Eq. 14: ŷ(t+d|t) = G_p u + G_F (y − G_m u) equals the steady-state filter's estimate") {
  for (int d : {3, 10}) {
    for (const StateSpace& ss : paper_state_spaces(d)) {
      const KalmanNoise noise{0.001, 0.1};
      SteadyStateKalmanFilter kf(ss, noise);
      const FilterTransferFunction tf = innovation_filter(ss, noise);
      const int k = ss.prediction_index(ss.d);
      std::mt19937_64 rng(5);
      std::normal_distribution<double> gauss(0.0, 1.0);
      Eigen::VectorXd xm = Eigen::VectorXd::Zero(ss.size());  // the model driven by u alone
      std::vector<double> ye, yf;
      double worst = 0.0;
      for (int t = 0; t < 2000; ++t) {
        const double y = std::sin(0.05 * t) + 0.3 * gauss(rng), u = gauss(rng);
        kf.measurement_update(y);
        ye.push_back(y - ss.theta.dot(xm));  // y − G_m u
        double f = 0.0;                      // G_F y_e by its difference equation
        for (std::size_t i = 0; i < tf.num.size() && i <= static_cast<std::size_t>(t); ++i)
          f += tf.num[i] * ye[static_cast<std::size_t>(t) - i];
        for (std::size_t i = 1; i < tf.den.size() && i <= static_cast<std::size_t>(t); ++i)
          f -= tf.den[i] * yf[static_cast<std::size_t>(t) - i];
        yf.push_back(f);
        worst = std::max(worst, std::abs(kf.x_hat()(k) - (xm(k) + f)));  // G_p u = x_m at the index of x_n
        kf.time_update(u);
        xm = (ss.phi * xm + ss.lambda * u).eval();
      }
      CAPTURE(d, ss.offset, ss.n);
      CHECK(worst < 1e-9);
    }
  }
}

TEST_CASE("Eq. 26: the KFP's G_F(1) differs from 1 (first-order plant, Rw/Rv = 0.01)") {
  const StateSpace ss = augmented_state_space(first_order());
  const FilterTransferFunction tf = innovation_filter(ss, KalmanNoise{0.01, 1.0});
  const Eigen::VectorXd L = solve_filter_riccati(ss, {0.01, 1.0}).L;
  CHECK(std::abs(tf.dc_gain() - 1.0) > 1e-3);
  CHECK(tf.dc_gain() == Approx(state_space_gf(ss, L, 1.0).real()).epsilon(1e-10));
  WARN("KFP G_F(1) = " << tf.dc_gain() << " (first-order plant, d = 3, Rw/Rv = 0.01)");
}

TEST_CASE("Eq. 30: the MKFP's G_F(1) = 1") {
  for (const ArxModel& model : {first_order(), second_order()}) {
    for (double ratio : {1e-4, 1e-2, 1.0, 1e2}) {
      const StateSpace ss = disturbance_augmented_state_space(model);
      const Eigen::VectorXd L = solve_filter_riccati(ss, {ratio, 1.0}).L;
      const FilterTransferFunction tf = innovation_filter(ss, L);
      CAPTURE(model.order(), ratio);
      CHECK(std::abs(state_space_gf(ss, L, 1.0) - 1.0) < 1e-9);
      CHECK(std::abs(tf.dc_gain() - 1.0) < 1e-9);
    }
  }
}

TEST_CASE("filter poles lie inside the unit circle for Rw/Rv from 1e-6 to 1e3") {
  for (const StateSpace& ss : paper_state_spaces()) {
    double worst = 0.0;
    for (int i = 0; i <= 36; ++i) {
      const double ratio = std::pow(10.0, -6.0 + 0.25 * i);
      const FilterTransferFunction tf = innovation_filter(ss, KalmanNoise{ratio, 1.0});
      CAPTURE(ss.offset, ss.n, ratio);
      CHECK(tf.stable());
      CHECK(!tf.poles.empty());
      for (auto p : tf.poles) worst = std::max(worst, std::abs(p));
    }
    CHECK(worst < 1.0);
  }
}

TEST_CASE("the Smith predictor's exponential filter α / (1 − (1 − α) q⁻¹)") {
  const FilterTransferFunction tf = exponential_filter(0.4);
  CHECK(tf.dc_gain() == Approx(1.0).epsilon(1e-15));
  REQUIRE(tf.poles.size() == 1);
  CHECK(tf.poles[0].real() == Approx(0.6));
  const std::vector<double> h = tf.impulse_response(5);
  for (int j = 0; j < 5; ++j) CHECK(h[static_cast<std::size_t>(j)] == Approx(0.4 * std::pow(0.6, j)));
  const FilterTransferFunction none = exponential_filter(1.0);
  CHECK(none.den.size() == 1);
  CHECK(none.poles.empty());
  CHECK(std::abs(none.frequency_response(1.0) - 1.0) < 1e-15);
  CHECK_THROWS_AS(exponential_filter(0.0), ParamError);
  CHECK_THROWS_AS(exponential_filter(1.5), ParamError);
}

TEST_CASE("characteristic_polynomial of a non-Hessenberg matrix") {
  Eigen::Matrix3d a;
  a << 0.5, 0.1, 0.0, 0.2, 0.3, 0.1, 0.4, 0.0, -0.2;  // a(2,0) ≠ 0
  const std::vector<double> c = characteristic_polynomial(a);
  // det(λI − A) = λ³ − tr λ² + (sum of principal 2×2 minors) λ − det.
  const double m2 = (0.5 * 0.3 - 0.1 * 0.2) + (0.5 * -0.2 - 0.0 * 0.4) + (0.3 * -0.2 - 0.1 * 0.0);
  REQUIRE(c.size() == 4);
  CHECK(c[0] == 1.0);
  CHECK(c[1] == Approx(-a.trace()).margin(1e-15));
  CHECK(c[2] == Approx(m2).margin(1e-15));
  CHECK(c[3] == Approx(-a.determinant()).margin(1e-15));
}

TEST_CASE("spectrum: the eigenvalues, spectral radius and covariance factor core shares") {
  // a rotation by 0.7 rad scaled by 0.9, beside a real eigenvalue −0.5
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3, 3);
  a << 0.9 * std::cos(0.7), -0.9 * std::sin(0.7), 0.0, 0.9 * std::sin(0.7), 0.9 * std::cos(0.7), 0.0, 0.0, 0.0, -0.5;
  auto ev = delaylab::eigenvalues(a);
  REQUIRE(ev.size() == 3);
  std::sort(ev.begin(), ev.end(), [](auto x, auto y) { return x.imag() < y.imag(); });
  CHECK(std::abs(ev[0] - std::polar(0.9, -0.7)) < 1e-12);
  CHECK(std::abs(ev[1] - std::complex<double>(-0.5, 0.0)) < 1e-12);
  CHECK(std::abs(ev[2] - std::polar(0.9, 0.7)) < 1e-12);
  CHECK(delaylab::spectral_radius(a) == Approx(0.9).epsilon(1e-13));
  CHECK(delaylab::spectral_radius(Eigen::MatrixXd()) == 0.0);
  CHECK(delaylab::eigenvalues(Eigen::MatrixXd()).empty());
  CHECK_THROWS_AS(delaylab::eigenvalues(Eigen::MatrixXd::Zero(2, 3)), delaylab::Error);

  const Eigen::VectorXd s = delaylab::symmetric_eigenvalues(Eigen::Vector3d(3.0, 1.0, 2.0).asDiagonal().toDenseMatrix());
  REQUIRE(s.size() == 3);
  CHECK(s(0) == Approx(1.0));
  CHECK(s(1) == Approx(2.0));
  CHECK(s(2) == Approx(3.0));

  // a singular covariance (rank 2 of 3): F Fᵀ gives it back
  Eigen::MatrixXd g(3, 2);
  g << 1.0, 0.5, -2.0, 0.25, 0.0, 3.0;
  const Eigen::MatrixXd p = g * g.transpose();
  const Eigen::MatrixXd f = delaylab::covariance_factor(p);
  CHECK((f * f.transpose() - p).norm() < 1e-12 * p.norm());
}
