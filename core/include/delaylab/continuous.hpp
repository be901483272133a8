// Continuous-time process models, sampled exactly with a zero-order hold.
//
//   G(s) = K e^(−θs) N(s)/D(s),   N, D in descending powers of s, deg N ≤ deg D = n
//
// The loop's hold (docs/conventions.md, convention 1): u(t) is applied from the instant
// t·Ts, just after y(t) is measured, and held until (t+1)·Ts; y(t) is the
// output at t·Ts, before u(t) acts. The dead time θ = (d + f)·Ts, d whole
// samples and 0 ≤ f < 1, is exact. With a realization
//
//   ẋ = A x + B u_c(τ − θ),   y = C x + D0 u_c(τ − θ)        of K N(s)/D(s)
//
// the delayed input is u(k−d−1) over the first f·Ts of a period and u(k−d)
// over the rest (the modified z-transform of the hold), so that
//
//   Φ  = e^{A Ts},   Γ(τ) = ∫₀^τ e^{Aσ} dσ B
//   Γa = Γ((1 − f) Ts),   Γb = e^{A(1−f)Ts} Γ(f Ts)
//   x(k+1) = Φ x(k) + Γa u(k−d) + Γb u(k−d−1),   y(k) = C x(k) + D0 u(k−d−1)
//
// Each of Φ, Γa, Γ(f Ts) is a block of one matrix exponential of the
// augmented matrix [A B; 0 0]·τ (Eigen's MatrixFunctions: scaling and
// squaring with Padé approximants). The result is an ArxModel (model.hpp,
// convention 2): A(q⁻¹) = det(I − Φ q⁻¹), B' from the Markov parameters hₖ
// of the sampled system (q⁻¹ B' = A(q⁻¹) Σ hₖ q⁻ᵏ), delay = d, ts = Ts. When
// f > 0 (or D0 ≠ 0) B' has n + 1 coefficients, and A is padded with a zero
// coefficient a_{n+1} = 0, so that len(b) ≤ len(a) and every predictor and
// controller works on it unchanged.
//
// The named forms (the plant plugins fopdt, sopdt, ipdt, tf, and
// `[model] from = "<form>"`) declare their parameters here, once:
//   fopdt  K e^(−θs) / (τs + 1)                       gain, tau (τ < 0: unstable), theta
//   sopdt  K e^(−θs) / ((τ1 s + 1)(τ2 s + 1))         gain, tau1, tau2, theta
//          K ωn² e^(−θs) / (s² + 2ζωn s + ωn²)        gain, zeta, omega_n, theta
//   ipdt   K e^(−θs) / s,  K e^(−θs) / (s(τs + 1))   gain, tau (0: none), theta
//   tf     K e^(−θs) N(s)/D(s)                        gain, num, den, theta
// Times are in seconds.
#pragma once

#include <delaylab/limits.hpp>
#include <delaylab/model.hpp>
#include <delaylab/params.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

struct ContinuousModel {
  double gain = 1.0;                // K
  std::vector<double> num = {1.0};  // N(s) = n0 s^m + … + nm
  std::vector<double> den;          // D(s) = d0 s^n + … + dn, d0 ≠ 0
  double dead_time = 0.0;           // θ ≥ 0, seconds
  // The parameter that sets the lags, named when the model cannot be
  // sampled at a Ts (sample_zoh): "den", or a form's tau, tau1, omega_n.
  std::string lag_parameter = "den";
  // The time constants τᵢ when the model is K / Π (τᵢ s + 1) (fopdt, sopdt
  // by tau1 and tau2; empty otherwise): sample_zoh samples it again as a
  // cascade of lags when the companion form does not hold, as with lags far
  // apart (τ1 = 1e-18 s beside τ2 = 3 s at Ts = 1 s).
  std::vector<double> lags;

  // Throws ParamError naming gain, num, den or theta when the model is unusable.
  void validate() const;
};

// θ = (samples + fraction)·ts, 0 ≤ fraction < 1; a θ within 10⁻⁹ samples of
// the sampling grid is on it.
struct DeadTimeSplit {
  long samples = 0;
  double fraction = 0.0;
};
DeadTimeSplit split_dead_time(double theta, double ts);

// The model sampled with a zero-order hold at `ts` seconds (above). Throws
// ParamError: "ts" when ts is not positive, "theta" when the dead time is
// more than max_dead_time_samples samples, "den" when the order is beyond
// max_order (<delaylab/limits.hpp>: what the loop's state space can hold),
// and lag_parameter when the sampled model does not hold in double precision:
// its coefficients not finite, its static gain B'(1)/Ã(1) not K·N(0)/D̃(0)·Tsʳ
// (r integrators, Ã and D̃ without them; their poles at 1 must be there), or
// its poles' product det Φ not e^{Ts·Σp} (Σp = −d1/d0), each to
// sampling_tolerance relative. A lag far faster than Ts (τ = 1e-17 s at 1 s)
// or a high order of repeated poles ((s + 1)^40: its A(q⁻¹) needs more digits
// than a double has) fails this.
ArxModel sample_zoh(const ContinuousModel& model, double ts);
inline constexpr double sampling_tolerance = 1e-6;
inline constexpr long max_dead_time_samples = max_delay;

// "fopdt", "sopdt", "ipdt", "tf".
const std::vector<std::string>& continuous_forms();
// The parameters of a form (gain, tau, theta, …; not ts), as the plant
// plugins and [model] declare them. Throws Error for an unknown form.
std::vector<ParamDecl> continuous_form_parameters(std::string_view form);
// The model of a form from its validated parameters; throws ParamError
// naming the parameter when they do not make one (τ = 0, both sopdt forms, …).
ContinuousModel continuous_form_model(std::string_view form, const Params& params);

}  // namespace delaylab
