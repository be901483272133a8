#include <delaylab/lyapunov.hpp>

#include <delaylab/errors.hpp>

#include <string>

namespace delaylab {

Eigen::MatrixXd solve_discrete_lyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q) {
  const Eigen::Index n = a.rows();
  if (a.cols() != n || q.rows() != n || q.cols() != n)
    throw Error("Lyapunov equation: A and Q must be square and of one size");
  Eigen::MatrixXd p = q, ak = a, next(n, n);
  // A_k = A^(2^k). The terms still to come are A_k (…) A_kᵀ, so once
  // ‖A_k‖₁‖A_k‖∞ is below 1e-20 they are below rounding against P.
  for (int k = 0; k < 64; ++k) {
    next.noalias() = ak * p;
    p.noalias() += next * ak.transpose();
    if (!p.allFinite()) break;
    const double norm_inf = ak.cwiseAbs().rowwise().sum().maxCoeff(), norm_1 = ak.cwiseAbs().colwise().sum().maxCoeff();
    if (norm_inf * norm_1 < 1e-20) return 0.5 * (p + p.transpose());
    next.noalias() = ak * ak;
    ak.swap(next);
  }
  throw Error("Lyapunov equation: A is not stable (its spectral radius is ≥ 1), no stationary covariance");
}

}  // namespace delaylab
