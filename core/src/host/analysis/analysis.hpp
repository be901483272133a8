// The innovation-model analysis of the experiment's
// predictor at steady state (Eqs. 14-15): ŷ(t+d|t) = G_p u(t) + G_F [y(t) − G_m u(t)].
//
// kfp, mkfp: the Riccati solution and gain for the predictor's Rw/Rv on the
// design model (Eqs. 6-7, or 28 for mkfp; a time-varying filter converges to
// this), G_F = e_kᵀ(I − Φ̄q⁻¹)⁻¹L, the eigenvalues of Φ̄ = Φ − LΘΦ, and the
// multiplications per sample of the dense and structured implementations
// (counted by running the filter on a counting scalar). smith: G_F is the
// exponential filter α/(1 − (1−α)q⁻¹). imc: its designed or given filter.
// filtered_smith: G_F is its predictor filter F_r (horizon d), with the
// poles 1 − q⁻ᵈF_r cancels and the stable S = G_p(1 − q⁻ᵈF_r) (predictor_filters.hpp).
// Other predictors have no declared innovation form.
//
// JSON: {predictor, model: {a, b, delay}, rw_over_rv, kalman_gain (state
// order of Eqs. 6-7 or 28, x_p first), riccati (row-major), filter_poles
// ([re, im] of G_F's poles), filter_eigenvalues (of Φ̄), stable, gf: {num, den
// (powers of q⁻¹, den[0] = 1), dc_gain}, multiplications: {dense, structured}
// for the predictor's mode, multiplications_all: {mode: {implementation:
// {multiplications, divisions, additions}}}; filtered_smith: cancelled_poles
// ([re, im]), s: {num, den}}.
#pragma once

#include "config.hpp"

#include <delaylab/innovation.hpp>

#include <nlohmann/json.hpp>

namespace delaylab {

// The analysis of the experiment's predictor on its design model, as the
// JSON above; throws Error for a predictor without an innovation form.
nlohmann::json analyze_predictor(const Experiment& e);

}  // namespace delaylab

namespace delaylab {

struct ExactAnalysis;

// The exact closed-loop analysis (exact.hpp) as JSON: {linear, not_linear
// (one line a plugin without a realization), states, poles ([re, im]),
// spectral_radius, stable, stationary_variance: {e, e_true, u, du, pred}
// (null where none exists, with not_stationary saying why), offsets:
// {setpoint_step, load_step} (e(∞) per unit step), margins: {gain_margin,
// gain_margin_db, phase_crossover, phase_margin_deg, gain_crossover,
// delay_margin, delay_margin_samples, delay_margin_verified,
// gain_margin_lower (0: none, with gain_margin_lower_note), gain_margin_lower_db,
// gain_margin_lower_crossover, ms, ms_omega, mt, mt_omega, delay_margin_s
// (a plant with a sample time), delay_margin_note (why it is infinite)} (ω in
// rad/sample, delays in samples), expected: {metric: value} over the
// experiment's window}.
nlohmann::json closed_loop_json(const Experiment& e, const ExactAnalysis& a);

}  // namespace delaylab
