// Innovation-model analysis of the steady-state KFP (Eqs. 14-15, 26, 30).
//
// With the steady-state filter x̂ = x̄ + L (y − Θ x̄), x̄⁺ = Φ x̂ + Λ u and the
// open-loop model state x_m⁺ = Φ x_m + Λ u (Θ x_m = G_m u, x_m at the index
// prediction_index(d) is G_p u), z = x̂ − x_m obeys
//   z(t) = Φ̄ z(t−1) + L [y(t) − G_m u(t)],   Φ̄ = (I − LΘ)Φ = Φ − LΘΦ,
// so ŷ(t+d|t) = G_p u(t) + G_F(q⁻¹) [y(t) − G_m u(t)]           (Eq. 14)
// with G_F(q⁻¹) = e_kᵀ (I − Φ̄ q⁻¹)⁻¹ L, k = prediction_index(d). The same
// holds for the MKFP on the state space of Eq. 28 (x_p of the model is 0).
// den(q⁻¹) = det(I − Φ̄ q⁻¹) (characteristic polynomial of Φ̄) and
// num = den × (impulse response e_kᵀ Φ̄ʲ L) truncated to degree N−1, which is
// exact by Cayley-Hamilton. Trailing coefficients below 1e-12 of the largest
// one are dropped (the delay chain gives Φ̄ eigenvalues at 0).
#pragma once

#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>

#include <Eigen/Core>
#include <complex>
#include <vector>

namespace delaylab {

// A discrete transfer function num(q⁻¹)/den(q⁻¹), coefficients in powers of q⁻¹.
struct FilterTransferFunction {
  std::vector<double> num;                  // b0 + b1 q⁻¹ + …
  std::vector<double> den;                  // 1 + a1 q⁻¹ + …, den[0] = 1
  std::vector<std::complex<double>> poles;  // roots of den in q (the nonzero eigenvalues of Φ̄)

  // num/den at a given value of q⁻¹.
  std::complex<double> evaluate(std::complex<double> q_inv) const;
  // G_F(e^{jω}), ω in rad/sample.
  std::complex<double> frequency_response(double omega) const;
  // G_F(1), the steady-state gain (Eqs. 26, 30).
  double dc_gain() const;
  // All poles strictly inside the unit circle.
  bool stable() const;
  // The first `count` samples of the impulse response (long division).
  std::vector<double> impulse_response(int count) const;
};

// G_F of the steady-state filter with measurement-update gain `gain` on `ss`.
FilterTransferFunction innovation_filter(const StateSpace& ss, const Eigen::VectorXd& gain);
// The same with the gain from solve_filter_riccati(ss, noise).
FilterTransferFunction innovation_filter(const StateSpace& ss, const KalmanNoise& noise);

// The transfer function num(q⁻¹)/den(q⁻¹) of x(t+1) = A x(t) + b u(t),
// y(t) = c x(t) + d u(t): den = det(I − A q⁻¹), and num = den × the impulse
// response (d, cb, cAb, …) truncated to degree N, exact by Cayley-Hamilton.
FilterTransferFunction transfer_function(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                                         const Eigen::RowVectorXd& c, double d);
// The same without its poles (empty): num and den only, for a caller that
// only evaluates it (a root finding is most of transfer_function's cost).
FilterTransferFunction transfer_function_coefficients(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                                                      const Eigen::RowVectorXd& c, double d);

// The Smith predictor's exponential filter (convention 8): α / (1 − (1−α) q⁻¹),
// 0 < α ≤ 1; α = 1 gives G_F = 1.
FilterTransferFunction exponential_filter(double alpha);

// det(I − A q⁻¹) = 1 + c1 q⁻¹ + … + c_N q⁻ᴺ (Hessenberg reduction and
// La Budde's recurrence), untrimmed.
std::vector<double> characteristic_polynomial(const Eigen::MatrixXd& a);

}  // namespace delaylab
