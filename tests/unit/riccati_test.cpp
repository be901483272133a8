// Steady-state Kalman gain (filter-form DARE, SDA) against a closed form,
// the time-varying filter iterated to convergence, and SLICOT's SB02OD.
#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>
#include <delaylab/spectrum.hpp>

#include "paper_models.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(1e-300, std::max(a.norm(), b.norm()));
}

}  // namespace

TEST_CASE("scalar model (n = 1, d = 0) matches the closed-form Riccati solution") {
  // M = φ² Rv M / (M + Rv) + Rw  ⇔  M² + (Rv(1 − φ²) − Rw) M − Rw Rv = 0.
  for (double a1 : {-0.9321, -0.5, 0.3, -1.2}) {
    for (double rw : {1e-4, 0.1, 1.0, 10.0}) {
      const double rv = 0.1, phi = -a1;
      const StateSpace ss = augmented_state_space({{a1}, {1.0}, 0, 1.0});
      const SteadyStateSolution sol = solve_filter_riccati(ss, {rw, rv});
      const double bq = rv * (1.0 - phi * phi) - rw;
      const double m = (-bq + std::sqrt(bq * bq + 4.0 * rw * rv)) / 2.0;
      CAPTURE(a1, rw);
      CHECK(sol.M(0, 0) == Approx(m).epsilon(1e-12));
      CHECK(sol.L(0) == Approx(m / (m + rv)).epsilon(1e-12));
      CHECK(sol.P(0, 0) == Approx(m * rv / (m + rv)).epsilon(1e-12));
      CHECK(sol.phi_bar(0, 0) == Approx(phi * rv / (m + rv)).epsilon(1e-12));
    }
  }
}

TEST_CASE("steady-state solution: small residual, stable Φ̄, equal to the converged time-varying filter") {
  for (const StateSpace& ss : paper_state_spaces()) {
    for (double ratio : {1e-2, 1.0, 1e2}) {
      const KalmanNoise noise{ratio * 0.1, 0.1};
      const SteadyStateSolution sol = solve_filter_riccati(ss, noise);
      CAPTURE(ss.offset, ss.n, ratio, sol.iterations);
      CHECK(sol.residual < 1e-12);
      CHECK(sol.spectral_radius < 1.0);
      CHECK(sol.iterations < 40);
      // The Riccati equation written out (filter form), independently of the solver.
      const Eigen::MatrixXd r1 = noise.rw * ss.gamma * ss.gamma.transpose();
      const Eigen::VectorXd pm = ss.phi * sol.M * ss.theta.transpose();
      const double s = ss.theta.dot(sol.M * ss.theta.transpose()) + noise.rv;
      const Eigen::MatrixXd rhs = ss.phi * sol.M * ss.phi.transpose() - pm * pm.transpose() / s + r1;
      CHECK(rel(sol.M, rhs) < 1e-12);
      // M and P are symmetric positive semidefinite.
      CHECK((sol.M - sol.M.transpose()).norm() == 0.0);
      CHECK(symmetric_eigenvalues(sol.P)(0) > -1e-12 * sol.P.norm());

      // Eqs. 8-12 from M(0) = I; the covariances do not depend on the data.
      KalmanFilter tv(ss, noise, Implementation::dense);
      for (int t = 0; t < 3000; ++t) {
        tv.measurement_update(0.0);
        tv.time_update(0.0);
      }
      const Eigen::MatrixXd m_before = tv.M();
      tv.measurement_update(0.0);
      CHECK(rel(m_before, sol.M) < 1e-10);
      CHECK(rel(tv.P(), sol.P) < 1e-10);
      CHECK(rel(tv.gain(), sol.L) < 1e-10);
    }
  }
}

TEST_CASE("gains depend only on Rw/Rv, M and P scale with Rv") {
  const StateSpace ss = augmented_state_space(second_order());
  const SteadyStateSolution a = solve_filter_riccati(ss, {0.01, 1.0});
  const SteadyStateSolution b = solve_filter_riccati(ss, {0.001, 0.1});
  CHECK(rel(a.L, b.L) < 1e-12);
  CHECK(rel(0.1 * a.M, b.M) < 1e-12);
}

TEST_CASE("Rw → 0 (Remark 2): L → 0 for the KFP") {
  const StateSpace ss = augmented_state_space(first_order());
  const SteadyStateSolution zero = solve_filter_riccati(ss, {0.0, 0.1});
  CHECK(zero.L.norm() == 0.0);
  CHECK(zero.M.norm() == 0.0);
  const SteadyStateSolution tiny = solve_filter_riccati(ss, {1e-9, 0.1});
  CHECK(tiny.L.norm() < 1e-3);
  CHECK(tiny.L.norm() > 0.0);
  // The MKFP's integrator needs some process noise, but a very little is fine.
  const SteadyStateSolution mk = solve_filter_riccati(disturbance_augmented_state_space(first_order()), {1e-7, 0.1});
  CHECK(mk.spectral_radius < 1.0);
  CHECK(mk.residual < 1e-10);
}

TEST_CASE("no stabilizing solution: a clear RiccatiError") {
  SECTION("the MKFP's integrating state x_p with Rw = 0 (unit-circle mode without noise)") {
    const StateSpace ss = disturbance_augmented_state_space(first_order());
    try {
      solve_filter_riccati(ss, {0.0, 0.1});
      FAIL("no exception");
    } catch (const RiccatiError& e) {
      const std::string msg = e.what();
      CHECK(msg.find("Rw = 0") != std::string::npos);
      CHECK(msg.find("spectral radius") != std::string::npos);
    }
  }
  SECTION("an unstable mode that Θ does not see (not detectable)") {
    StateSpace ss;
    ss.phi = Eigen::MatrixXd::Zero(2, 2);
    ss.phi(0, 0) = 1.5;
    ss.phi(1, 1) = 0.5;
    ss.lambda = Eigen::VectorXd::Ones(2);
    ss.gamma = Eigen::VectorXd::Ones(2);
    ss.theta = Eigen::RowVectorXd::Zero(2);
    ss.theta(1) = 1.0;
    ss.n = 2;
    CHECK_THROWS_AS(solve_filter_riccati(ss, {1.0, 1.0}), RiccatiError);
    CHECK_THROWS_WITH(solve_filter_riccati(ss, {1.0, 1.0}), Catch::Contains("Rw/Rv = 1") && Catch::Contains("detectable"));
    CHECK_THROWS_AS(solve_filter_riccati(ss, {0.0, 1.0}), RiccatiError);
  }
  SECTION("bad covariances are parameter errors") {
    const StateSpace ss = augmented_state_space(first_order());
    CHECK_THROWS_AS(solve_filter_riccati(ss, {-1.0, 0.1}), ParamError);
    CHECK_THROWS_AS(solve_filter_riccati(ss, {1.0, 0.0}), ParamError);
  }
}

#ifdef DELAYLAB_HAVE_SLICOT
extern "C" void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo, const char* jobl,
                        const char* sort, const int* n, const int* m, const int* p, const double* a, const int* lda,
                        const double* b, const int* ldb, const double* q, const int* ldq, const double* r,
                        const int* ldr, const double* l, const int* ldl, double* rcond, double* x, const int* ldx,
                        double* alfar, double* alfai, double* beta, double* s, const int* lds, double* t,
                        const int* ldt, double* u, const int* ldu, const double* tol, int* iwork, double* dwork,
                        const int* ldwork, int* bwork, int* info, std::size_t, std::size_t, std::size_t,
                        std::size_t, std::size_t, std::size_t);

namespace {
// SB02OD solves the control form X = AᵀXA − AᵀXB(R + BᵀXB)⁻¹BᵀXA + Q; the
// filter form is its dual: A = Φᵀ, B = Θᵀ, Q = ΓRwΓᵀ, R = Rv.
Eigen::MatrixXd slicot_filter_riccati(const StateSpace& ss, const KalmanNoise& noise) {
  const int n = ss.size(), m = 1, p = 1;
  Eigen::MatrixXd a = ss.phi.transpose();
  Eigen::MatrixXd b = ss.theta.transpose();
  Eigen::MatrixXd q = noise.rw * ss.gamma * ss.gamma.transpose();
  Eigen::MatrixXd r = Eigen::MatrixXd::Constant(1, 1, noise.rv);
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(n, 1);
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(n, n);
  const int nn = 2 * n + m, n2 = 2 * n;
  std::vector<double> alfar(n2), alfai(n2), beta(n2), s(nn * nn), t(nn * n2), u(n2 * n2);
  const int ldwork = std::max({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m}) * 4;
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<int> iwork(static_cast<std::size_t>(std::max(m, n2))), bwork(static_cast<std::size_t>(n2));
  double rcond = 0.0, tol = 0.0;
  int info = -1;
  sb02od_("D", "B", "N", "U", "Z", "S", &n, &m, &p, a.data(), &n, b.data(), &n, q.data(), &n, r.data(), &m, l.data(),
          &n, &rcond, x.data(), &n, alfar.data(), alfai.data(), beta.data(), s.data(), &nn, t.data(), &nn, u.data(),
          &n2, &tol, iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  REQUIRE(info == 0);
  return x;
}
}  // namespace

TEST_CASE("steady-state covariance agrees with SLICOT SB02OD (generalized Schur method)") {
  for (const StateSpace& ss : paper_state_spaces()) {
    for (double ratio : {1e-4, 1e-2, 1.0, 1e2, 1e3}) {
      const KalmanNoise noise{ratio * 0.1, 0.1};
      const SteadyStateSolution sol = solve_filter_riccati(ss, noise);
      const Eigen::MatrixXd x = slicot_filter_riccati(ss, noise);
      CAPTURE(ss.offset, ss.n, ratio);
      CHECK(rel(sol.M, x) < 1e-8);
      const Eigen::VectorXd lx = x * ss.theta.transpose() / (ss.theta.dot(x * ss.theta.transpose()) + noise.rv);
      CHECK(rel(sol.L, lx) < 1e-8);
    }
  }
}
#else
TEST_CASE("steady-state covariance agrees with SLICOT SB02OD", "[!mayfail]") {
  WARN("built without libslicot: the SB02OD comparison is skipped");
}
#endif
