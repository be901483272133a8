// The designed filters of the `imc` and `filtered_smith` predictors, defined
// once here so that each plugin and `delaylab analyze` (which shows a
// predictor's filter, Eqs. 14-15) use the same numbers.
//
// Polynomials are in the backward shift w = q⁻¹, ascending powers:
// p = [p0, p1, …] is p0 + p1 q⁻¹ + … (docs/conventions.md, convention 2).
//
// IMC (the paper's Fig. 6 with a designed filter instead of the Kalman gain;
// Garcia and Morari, 1982):
//   ŷ(t+d|t) = G_p u(t) + G_F(q⁻¹) [y(t) − G_m u(t)],
//   G_F = (1 − λ)^r / (1 − λ q⁻¹)^r:  unit static gain, r-fold pole at λ.
//
// Filtered Smith predictor (Normey-Rico and Camacho, "Dead-time compensators:
// a survey", Control Eng. Practice 16, 2008; "Unified approach for robust
// dead-time compensator design", J. Process Control 19, 2009), here derived
// in discrete time for the design model G_m = q⁻⁽¹⁺ᵈ⁾ B'/A:
//   ŷ(t+h|t) = q⁻⁽ᵈ⁻ʰ⁾ G_p u(t) + F_h [y(t) − G_m u(t)]
//            = S_h u(t) + F_h y(t),   S_h = q⁻⁽ᵈ⁻ʰ⁾ G_p (1 − q⁻ʰ F_h).
// A = A_u A_s, A_u holding the roots of A (in q) at or outside the unit
// circle. F_h = N(q⁻¹)/(1 − λ q⁻¹)^k is chosen so that
//   U = A_u (1 − q⁻¹) divides (1 − λq⁻¹)^k − q⁻ʰ N,   k = deg U, deg N = k − 1,
// i.e. 1 − q⁻ʰ F_h vanishes at every unstable or integrating pole of the
// model (so S_h = q⁻⁽¹⁺ᵈ⁻ʰ⁾ B' (1 − q⁻¹) Q / (A_s (1 − λq⁻¹)^k) with
// (1 − λq⁻¹)^k − q⁻ʰ N = U Q has no unstable pole left: it is computed by
// this exact polynomial division and realised as a stable filter) and at
// q = 1 once more (F_h(1) = 1: the prediction is offset-free; for an
// integrating model this makes the zero double, which is what rejects a
// step load at the input with a PI controller). N is the unique solution of
// degree < k of q⁻ʰ N ≡ (1 − λq⁻¹)^k (mod U), a k×k linear system. On a
// stable model U = 1 − q⁻¹ and F_h = (1 − λ)/(1 − λq⁻¹): the Smith
// predictor with the exponential filter α = 1 − λ (convention 8).
#pragma once

#include <delaylab/innovation.hpp>
#include <delaylab/model.hpp>

#include <complex>
#include <vector>

namespace delaylab {

// The roots in q of p(q⁻¹) = p0 + p1 q⁻¹ + … + p_D q⁻ᴰ (p0 ≠ 0), i.e. of
// p0 qᴰ + p1 qᴰ⁻¹ + … + p_D; none for a constant.
std::vector<std::complex<double>> polynomial_roots(const std::vector<double>& p);

// The product of two polynomials.
std::vector<double> polynomial_product(const std::vector<double>& a, const std::vector<double>& b);

// IMC filter (1 − λ)^r / (1 − λq⁻¹)^r, 0 ≤ λ < 1, r ≥ 1; its poles are λ,
// r times, exactly. Throws ParamError naming `lambda` or `order`.
FilterTransferFunction imc_filter(double lambda, int order);

// A filter num/den given by a user, normalised to den[0] = 1, with its
// poles. Throws ParamError naming `filter_num` or `filter_den` when den[0]
// = 0, a coefficient is not finite, or a pole is on or outside the unit
// circle (the predictor would diverge by itself).
FilterTransferFunction rational_filter(std::vector<double> num, std::vector<double> den);

// The filtered Smith predictor of horizon h (1 ≤ h ≤ d, or h = 0 when d = 0:
// the filtered estimate of y(t) itself) for `model`, as one
// difference equation over the common denominator A_s (1 − λq⁻¹)^k:
//   den ŷ(t+h|t) = u_num u(t) + y_num y(t),
//   den = A_s (1 − λq⁻¹)^k,  u_num = q⁻⁽¹⁺ᵈ⁻ʰ⁾ B' (1 − q⁻¹) Q,  y_num = A_s N.
// u_num[0] = 0: the prediction reads u up to u(t−1).
struct FilteredSmithDesign {
  int horizon = 0;
  std::vector<double> unstable;  // A_u: the factor of A with the roots at or outside the unit circle
  std::vector<double> stable;    // A_s = A / A_u
  std::vector<std::complex<double>> cancelled_poles;  // the roots in q of U = A_u (1 − q⁻¹)
  FilterTransferFunction filter;  // F_h = N / (1 − λq⁻¹)^k, its poles λ (k times)
  std::vector<double> quotient;   // Q = ((1 − λq⁻¹)^k − q⁻ʰ N) / U
  std::vector<double> den, u_num, y_num;
};

// Throws ParamError naming `lambda` (outside [0, 1)) or Error when the model
// cannot be factored (the division leaves a remainder beyond rounding).
FilteredSmithDesign filtered_smith_design(const ArxModel& model, double lambda, int horizon);

}  // namespace delaylab
