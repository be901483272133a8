// The discrete Lyapunov (Stein) equation P = A P Aᵀ + Q, for a stable A:
// P = Σ_k Aᵏ Q Aᵏᵀ, the stationary covariance of x(t+1) = A x(t) + w(t),
// E[w wᵀ] = Q.
//
// Solved by the squared Smith iteration (R. A. Smith, "Matrix equation
// XA + BX = C", SIAM J. Appl. Math. 16, 1968): P₀ = Q, A₀ = A,
// P_{k+1} = P_k + A_k P_k A_kᵀ, A_{k+1} = A_k², which doubles the number
// of terms of the sum at each step, so about log₂(log ε / log ρ(A)) steps
// (12 for ρ = 0.99). The tests check it against SLICOT's SB03MD. In the
// plugin API: the exact analysis and the disturbances' stationary starts use it.
#pragma once

#include <Eigen/Core>

namespace delaylab {

// Throws Error when A is not stable (the sum does not converge).
Eigen::MatrixXd solve_discrete_lyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q);

}  // namespace delaylab
