// Steady-state Kalman gain: the filter-form discrete algebraic Riccati
// equation solved by the structure-preserving doubling algorithm (SDA,
// Chu, Fan & Lin 2005). SDA needs no inverse of Φ, which is singular here
// (the delay chain), and converges quadratically: the error after k steps
// falls like ρ(Φ̄)^(2^k).
#include <delaylab/kalman.hpp>
#include <delaylab/spectrum.hpp>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace delaylab {
namespace {

std::string describe(const KalmanNoise& noise) {
  std::ostringstream o;
  o << "Rw = " << noise.rw << ", Rv = " << noise.rv << ", Rw/Rv = " << noise.rw / noise.rv;
  return o.str();
}

Eigen::MatrixXd symmetric(const Eigen::MatrixXd& m) { return 0.5 * (m + m.transpose()); }

}  // namespace

SteadyStateSolution solve_filter_riccati(const StateSpace& ss, const KalmanNoise& noise) {
  const Eigen::Index n = ss.phi.rows();
  if (n == 0 || ss.phi.cols() != n || ss.gamma.size() != n || ss.theta.size() != n)
    throw Error("filter Riccati equation: Φ must be square and Γ, Θ of the same size");
  if (!std::isfinite(noise.rw) || noise.rw < 0.0)
    throw ParamError("rw", "the process noise covariance Rw must be finite and ≥ 0");
  if (!std::isfinite(noise.rv) || noise.rv <= 0.0)
    throw ParamError("rv", "the measurement noise covariance Rv must be finite and > 0");

  // Dual (control) form X = AᵀXA − AᵀXB(R + BᵀXB)⁻¹BᵀXA + Q with A = Φᵀ,
  // B = Θᵀ, scaled by 1/Rv: R = 1, Q = (Rw/Rv) ΓΓᵀ; then M = Rv X.
  // SDA: A₀ = A, G₀ = B R⁻¹ Bᵀ, H₀ = Q;
  //   W = I + G H,  A⁺ = A W⁻¹ A,  G⁺ = G + A W⁻¹ G Aᵀ,  H⁺ = H + Aᵀ H W⁻¹ A,
  // and H → X. (I + G H is invertible: G, H ⪰ 0.)
  const double q = noise.rw / noise.rv;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd A = ss.phi.transpose();
  Eigen::MatrixXd G = ss.theta.transpose() * ss.theta;
  Eigen::MatrixXd H = q * ss.gamma * ss.gamma.transpose();
  int iterations = 0;
  bool converged = false;
  constexpr int max_iterations = 200;
  for (; iterations < max_iterations; ++iterations) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(I + G * H);
    const Eigen::MatrixXd wa = lu.solve(A);  // W⁻¹ A
    const Eigen::MatrixXd wg = lu.solve(G);  // W⁻¹ G
    const Eigen::MatrixXd h_next = symmetric(H + A.transpose() * H * wa);
    G = symmetric(G + A * wg * A.transpose());
    A = (A * wa).eval();
    const double change = (h_next - H).norm();
    H = h_next;
    if (!H.allFinite() || !G.allFinite() || !A.allFinite()) break;
    if (change <= 1e-14 * H.norm() || change == 0.0) {
      converged = true;
      ++iterations;
      break;
    }
  }
  if (!converged)
    throw RiccatiError("no stabilizing solution of the filter Riccati equation (" + describe(noise) +
                       "): the doubling iteration " + (H.allFinite() ? "did not converge" : "diverged") + " after " +
                       std::to_string(iterations) +
                       " steps; the model is probably not detectable from y (an unstable mode that Θ does not see)");

  SteadyStateSolution sol;
  sol.iterations = iterations;
  sol.M = noise.rv * H;
  const Eigen::VectorXd h = sol.M * ss.theta.transpose();
  const double s = ss.theta.dot(h) + noise.rv;
  sol.L = h / s;
  sol.P = symmetric(sol.M - sol.L * h.transpose());
  sol.phi_bar = ss.phi - sol.L * (ss.theta * ss.phi);
  const Eigen::MatrixXd r1 = noise.rw * ss.gamma * ss.gamma.transpose();
  const Eigen::MatrixXd ric = ss.phi * sol.P * ss.phi.transpose() + r1;  // Eq. 12 at the fixed point
  sol.residual = (sol.M - ric).norm() / std::max({sol.M.norm(), r1.norm(), noise.rv});
  sol.spectral_radius = spectral_radius(sol.phi_bar);

  if (!(sol.spectral_radius < 1.0 - 1e-10)) {
    std::ostringstream o;
    o << "no stabilizing solution of the filter Riccati equation (" << describe(noise)
      << "): the filter transition matrix Φ − LΘΦ has spectral radius " << sol.spectral_radius
      << " ≥ 1; the model is not detectable from y, or a mode on the unit circle receives no process noise "
         "(e.g. the integrating disturbance state x_p of Eq. 28 with Rw = 0)";
    throw RiccatiError(o.str());
  }
  if (!(sol.residual < 1e-8)) {
    std::ostringstream o;
    o << "filter Riccati equation (" << describe(noise) << "): the solution's relative residual " << sol.residual
      << " is too large; the problem is too ill-conditioned (try a Rw/Rv closer to 1)";
    throw RiccatiError(o.str());
  }
  return sol;
}

}  // namespace delaylab
