// Eigenvalues of small dense matrices: of a state matrix (poles, stability)
// and of a covariance (its square-root factor, its smallest eigenvalue).
//
// Defined once, in the plugin API: an Eigen eigensolver compiled into a
// translation unit costs it 10–25 s of compile time, so the loop's analysis,
// the Kalman filter, the disturbances and the tests all call these instead
// of instantiating their own (docs/architecture.md, "Where each part lives").
#pragma once

#include <Eigen/Core>

#include <complex>
#include <vector>

namespace delaylab {

// The eigenvalues of a real square matrix (Eigen's real Schur form), in no
// particular order; none for an empty matrix.
std::vector<std::complex<double>> eigenvalues(const Eigen::MatrixXd& a);

// max |λ| over the eigenvalues of a real square matrix; 0 for an empty one.
double spectral_radius(const Eigen::MatrixXd& a);
// max |λ| over eigenvalues already computed; 0 for none.
double spectral_radius(const std::vector<std::complex<double>>& eigenvalues);

// An upper Hessenberg matrix orthogonally similar to a square `a` (Q aQᵀ,
// Householder reflections): the same eigenvalues and characteristic polynomial.
Eigen::MatrixXd hessenberg_form(const Eigen::MatrixXd& a);

// The eigenvalues of a symmetric matrix, ascending (only its lower triangle is read).
Eigen::VectorXd symmetric_eigenvalues(const Eigen::MatrixXd& a);

// A factor F with F Fᵀ = P, for a symmetric positive semidefinite P (its
// eigenvectors scaled by the square roots of its eigenvalues, those that
// rounding made slightly negative taken as 0): x = F z with z ~ N(0, I)
// draws x ~ N(0, P).
Eigen::MatrixXd covariance_factor(const Eigen::MatrixXd& p);

}  // namespace delaylab
