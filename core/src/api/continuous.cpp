#include <delaylab/continuous.hpp>

#include <delaylab/errors.hpp>
#include <delaylab/innovation.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <optional>

namespace delaylab {

namespace {

std::string num_text(double v) { return format_value(ParamValue(v)); }

std::vector<double> without_leading_zeros(const std::vector<double>& p) {
  auto first = std::find_if(p.begin(), p.end(), [](double c) { return c != 0.0; });
  return {first, p.end()};
}

// A realization of K N(s)/D(s) in controllable canonical form: D made monic,
// s^n + d1 s^(n−1) + … + dn; D0 = K n0 / d0 when deg N = n, and C from the
// strictly proper rest.
struct Realization {
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  Eigen::RowVectorXd C;
  double D0 = 0.0;
  bool cascade = false;  // realize_cascade: A upper bidiagonal, B in the last state only
};

Realization realize(const ContinuousModel& m) {
  const std::vector<double> den = m.den;
  const int n = static_cast<int>(den.size()) - 1;
  std::vector<double> num(static_cast<std::size_t>(n + 1), 0.0);  // N padded to degree n, over d0
  const std::vector<double> given = without_leading_zeros(m.num);
  std::copy(given.begin(), given.end(), num.end() - static_cast<std::ptrdiff_t>(given.size()));
  for (double& c : num) c *= m.gain / den[0];
  Realization r;
  r.A = Eigen::MatrixXd::Zero(n, n);
  r.B = Eigen::VectorXd::Zero(n);
  r.C = Eigen::RowVectorXd::Zero(n);
  r.D0 = num[0];
  for (int i = 0; i < n; ++i) {
    const double di = den[static_cast<std::size_t>(i + 1)] / den[0];
    r.A(0, i) = -di;
    r.C(i) = num[static_cast<std::size_t>(i + 1)] - num[0] * di;
    if (i + 1 < n) r.A(i + 1, i) = 1.0;
  }
  if (n > 0) r.B(0) = 1.0;
  return r;
}

// K / Π (τᵢ s + 1) as a cascade of lags, the output's first: ẋᵢ = (x_{i+1} − xᵢ)/τᵢ,
// ẋ_m = (u − x_m)/τ_m, y = K x₁. Its A is triangular with the poles −1/τᵢ on
// its diagonal, however far apart they are, where the companion form mixes
// them into coefficients (τ1 = 1e-18 s beside τ2 = 3 s: 1e18 and 3e17).
Realization realize_cascade(const ContinuousModel& m) {
  const Eigen::Index n = static_cast<Eigen::Index>(m.lags.size());
  Realization r;
  r.A = Eigen::MatrixXd::Zero(n, n);
  r.B = Eigen::VectorXd::Zero(n);
  r.C = Eigen::RowVectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double rate = 1.0 / m.lags[static_cast<std::size_t>(i)];
    r.A(i, i) = -rate;
    if (i + 1 < n) r.A(i, i + 1) = rate;
  }
  r.B(n - 1) = 1.0 / m.lags.back();
  r.C(0) = m.gain;
  r.cascade = true;
  return r;
}

// e^T of an upper triangular T whose diagonal entries are apart (Parlett's
// recurrence: F_ii = e^{t_ii}, and F_ij from F T = T F), each exponential of
// a pole taken exactly, where scaling and squaring scales the slow poles of a
// stiff T below rounding. nullopt when two diagonal entries are within 1e-3
// of each other (relative): the recurrence divides by their difference.
std::optional<Eigen::MatrixXd> exp_triangular(const Eigen::MatrixXd& t) {
  const Eigen::Index n = t.rows();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (!(std::fabs(t(i, i) - t(j, j)) >= 1e-3 * std::max(std::fabs(t(i, i)), std::fabs(t(j, j)))))
        return std::nullopt;
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) f(i, i) = std::exp(t(i, i));
  for (Eigen::Index p = 1; p < n; ++p)
    for (Eigen::Index i = 0; i + p < n; ++i) {
      const Eigen::Index j = i + p;
      double s = t(i, j) * (f(j, j) - f(i, i));
      for (Eigen::Index k = i + 1; k < j; ++k) s += t(i, k) * f(k, j) - f(i, k) * t(k, j);
      f(i, j) = s / (t(j, j) - t(i, i));
    }
  return f;
}

// exp([A B; 0 0]·τ) = [e^{Aτ}  Γ(τ); 0 1]
struct Hold {
  Eigen::MatrixXd phi;
  Eigen::VectorXd gamma;
};
Hold hold(const Realization& r, double tau) {
  const Eigen::Index n = r.A.rows();
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 1, n + 1);
  m.topLeftCorner(n, n) = r.A * tau;
  m.topRightCorner(n, 1) = r.B * tau;
  if (r.cascade)  // [A B; 0 0] is upper triangular too, its last pole 0
    if (const auto e = exp_triangular(m)) return {e->topLeftCorner(n, n), e->topRightCorner(n, 1)};
  // Scaling and squaring of our own before Eigen's: its Padé approximant
  // is taken at a norm ≤ 1/2, however stiff the lag (‖Aτ‖ = 1e17 for τ = 1e-17 s
  // at Ts = 1 s, where Eigen's exp() alone gave e^{−2} for e^{−1e17}); the
  // squarings of [e^{Aτ} Γ; 0 1] then carry Γ along exactly as they would Φ.
  int squarings = 0;
  if (const double norm = m.cwiseAbs().colwise().sum().maxCoeff(); norm > 0.5 && std::isfinite(norm))
    squarings = std::min(1100, static_cast<int>(std::ceil(std::log2(norm / 0.5))));
  Eigen::MatrixXd e = (m * std::ldexp(1.0, -squarings)).exp();
  for (int k = 0; k < squarings; ++k) e = (e * e).eval();
  return {e.topLeftCorner(n, n), e.topRightCorner(n, 1)};
}

// Φ, Γa, Γb of a realization and the ArxModel they make (below sample_zoh).
ArxModel sample_realization(const Realization& r, const DeadTimeSplit& split, double ts);

// Refuses a sampled model that does not hold in double precision
// (continuous.hpp: sample_zoh), naming model.lag_parameter.
void check_sampled(const ContinuousModel& model, const ArxModel& sampled, double ts) {
  const std::string at = " when sampled at Ts = " + num_text(ts) + " s";
  const std::string advice =
      ": the model cannot be sampled to double precision at this Ts. A lag far faster than Ts can be left out of "
      "the model; a high order of repeated poles cannot be written as A(q⁻¹), B'(q⁻¹) in double precision: use "
      "a lower-order model, or a larger Ts";
  for (const std::vector<double>* coefficients : {&sampled.a, &sampled.b})
    for (double c : *coefficients)
      if (!std::isfinite(c)) throw ParamError(model.lag_parameter, "the sampled model's coefficients are not finite" + at + advice);
  const auto relative_error = [](double value, double want) { return std::fabs(value - want) / std::fabs(want); };
  // r integrators: D(s) = sʳ D̃(s); each is a factor (1 − q⁻¹) of A(q⁻¹),
  // divided out here (A = (1 − q⁻¹) Ã + A(1): ã_k = a_k + ã_{k−1})
  const std::vector<double>& den = model.den;
  std::size_t integrators = 0;
  while (integrators + 1 < den.size() && den[den.size() - 1 - integrators] == 0.0) ++integrators;
  std::vector<double> a = {1.0};
  a.insert(a.end(), sampled.a.begin(), sampled.a.end());
  for (std::size_t k = 0; k < integrators; ++k) {
    double scale = 0.0;
    for (double c : a) scale += std::fabs(c);
    std::vector<double> quotient(a.size() - 1);
    double running = 0.0;
    for (std::size_t i = 0; i + 1 < a.size(); ++i) {
      running += a[i];
      quotient[i] = running;
    }
    const double remainder = running + a.back();  // A(1)
    if (!(std::fabs(remainder) <= sampling_tolerance * scale))
      throw ParamError(model.lag_parameter, "the sampled model has lost the pole at z = 1 of its integrator" + at +
                                                " (A(1) = " + num_text(remainder) + ")" + advice);
    a = std::move(quotient);
  }
  // the static gain (of the model without its integrators): ZOH sampling
  // keeps G(s) at s → 0, and (z − 1)ʳ G(z) → Tsʳ K N(0)/D̃(0)
  double a1 = 0.0, b1 = 0.0;
  for (double c : a) a1 += c;
  for (double c : sampled.b) b1 += c;
  const double n0 = model.num.back(), d0 = den[den.size() - 1 - integrators];
  if (n0 != 0.0) {
    const double want = model.gain * n0 / d0 * std::pow(ts, static_cast<double>(integrators)), got = b1 / a1;
    if (!(relative_error(got, want) <= sampling_tolerance))
      throw ParamError(model.lag_parameter,
                       "the sampled model's static gain B'(1)/A(1) is " + num_text(got) + ", not " + num_text(want) +
                           (integrators ? " (Tsʳ K N(0)/D̃(0), r = " + std::to_string(integrators) + " integrators)"
                                        : " (K N(0)/D(0))") +
                           at + ", a relative error of " + num_text(relative_error(got, want)) + " > " +
                           num_text(sampling_tolerance) + advice);
  }
  // the poles' product: det Φ = e^{Ts·trace A} = e^{−Ts d1/d0} (Liouville), and
  // (−1)ⁿ aₙ = det Φ; an absolute floor of 1e-15 where it underflows to rounding
  const std::size_t order = den.size() - 1;
  if (order > 0) {
    const double want = std::exp(-ts * den[1] / den[0]);
    const double got = (order % 2 ? -1.0 : 1.0) * (order <= sampled.a.size() ? sampled.a[order - 1] : 0.0);
    if (!(std::fabs(got - want) <= sampling_tolerance * want + 1e-15))
      throw ParamError(model.lag_parameter, "the sampled model's poles are not e^{p·Ts}: their product is " +
                                                num_text(got) + ", not e^{Ts·Σp} = " + num_text(want) + at +
                                                " (its static gain is not to be trusted)" + advice);
  }
}

}  // namespace

void ContinuousModel::validate() const {
  if (!std::isfinite(gain) || gain == 0.0)
    throw ParamError("gain", "the gain K must be finite and not 0 (it is " + num_text(gain) + ")");
  if (den.empty()) throw ParamError("den", "D(s) needs at least one coefficient");
  if (den.front() == 0.0)
    throw ParamError("den", "the leading coefficient of D(s) is 0: write D(s) from its highest power of s that is not 0");
  for (double c : den)
    if (!std::isfinite(c)) throw ParamError("den", "coefficients must be finite");
  for (double c : num)
    if (!std::isfinite(c)) throw ParamError("num", "coefficients must be finite");
  const std::vector<double> n = without_leading_zeros(num);
  if (n.empty()) throw ParamError("num", "N(s) is 0: the process would not respond to u");
  if (n.size() > den.size())
    throw ParamError("num", "N(s) has degree " + std::to_string(n.size() - 1) + " but D(s) degree " +
                                std::to_string(den.size() - 1) +
                                ": the model must be proper (deg N ≤ deg D), or it differentiates the input");
  if (!std::isfinite(dead_time) || dead_time < 0.0)
    throw ParamError("theta", "the dead time θ must be ≥ 0 seconds (it is " + num_text(dead_time) + ")");
}

DeadTimeSplit split_dead_time(double theta, double ts) {
  const double x = theta / ts;
  const double whole = std::round(x);
  if (std::fabs(x - whole) <= 1e-9 * std::max(1.0, x)) return {static_cast<long>(whole), 0.0};
  const double d = std::floor(x);
  return {static_cast<long>(d), x - d};
}

ArxModel sample_zoh(const ContinuousModel& model, double ts) {
  model.validate();
  if (!std::isfinite(ts) || !(ts > 0.0))
    throw ParamError("ts", "the sample time Ts must be > 0 seconds (it is " + num_text(ts) + ")");
  if (model.dead_time / ts > static_cast<double>(max_dead_time_samples))
    throw ParamError("theta", "the dead time θ = " + num_text(model.dead_time) + " s is " +
                                  num_text(model.dead_time / ts) + " samples of Ts = " + num_text(ts) +
                                  " s; at most " + std::to_string(max_dead_time_samples) + " are simulated");
  // before the O(n³) realization: the sampled model is simulated, and solved for, with n + d states
  if (const std::size_t order = model.den.size() - 1; order > static_cast<std::size_t>(max_order))
    throw ParamError("den", "D(s) has degree " + std::to_string(order) + "; delaylab simulates orders n ≤ " +
                                std::to_string(max_order));
  const DeadTimeSplit split = split_dead_time(model.dead_time, ts);
  ArxModel out = sample_realization(realize(model), split, ts);
  try {
    check_sampled(model, out, ts);
  } catch (const ParamError&) {
    // a product of lags far apart: sampled again as their cascade, which
    // holds where the companion form does not; its own check decides
    if (model.lags.empty()) throw;
    out = sample_realization(realize_cascade(model), split, ts);
    check_sampled(model, out, ts);
  }
  return out;
}

namespace {
ArxModel sample_realization(const Realization& r, const DeadTimeSplit& split, double ts) {
  const double f = split.fraction;
  const Eigen::Index n = r.A.rows();

  // Φ, Γa = Γ((1 − f)Ts), Γb = e^{A(1−f)Ts} Γ(f Ts)
  Eigen::MatrixXd phi = Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd ga = Eigen::VectorXd::Zero(n), gb = Eigen::VectorXd::Zero(n);
  if (n > 0) {
    phi = hold(r, ts).phi;
    const Hold late = hold(r, (1.0 - f) * ts);
    ga = late.gamma;
    if (f > 0.0) gb = late.phi * hold(r, f * ts).gamma;
  }

  // A(q⁻¹) = det(I − Φq⁻¹); B' has n coefficients, or n + 1 when the
  // fraction or D0 reaches one sample further back (then A is padded)
  const std::vector<double> monic = characteristic_polynomial(phi);  // innovation.hpp: 1, c1 … cn
  const std::vector<double> a_phi(monic.begin() + 1, monic.end());
  const std::size_t nb = static_cast<std::size_t>(n) + ((f > 0.0 && n > 0) || r.D0 != 0.0 ? 1 : 0);
  std::vector<double> a(std::max<std::size_t>(nb, 1), 0.0);
  std::copy(a_phi.begin(), a_phi.end(), a.begin());

  // Markov parameters: h1 = CΓa + D0, hk = CΦ^(k−1)Γa + CΦ^(k−2)Γb
  std::vector<double> h(nb + 1, 0.0);
  Eigen::VectorXd pa = ga, pb = gb;
  if (nb >= 1) h[1] = (n > 0 ? r.C.dot(pa) : 0.0) + r.D0;
  for (std::size_t k = 2; k <= nb; ++k) {
    pa = phi * pa;  // Φ^(k−1) Γa
    h[k] = r.C.dot(pa) + r.C.dot(pb);
    pb = phi * pb;  // Φ^(k−1) Γb, for the next k
  }
  // q⁻¹ B' = A · Σ hk q⁻ᵏ: bj = Σ_{i<j} a_i h_{j−i}, a0 = 1
  std::vector<double> b(nb, 0.0);
  for (std::size_t j = 1; j <= nb; ++j) {
    double s = h[j];
    for (std::size_t i = 1; i < j && i <= a.size(); ++i) s += a[i - 1] * h[j - i];
    b[j - 1] = s;
  }

  ArxModel out;
  out.a = std::move(a);
  out.b = std::move(b);
  out.delay = static_cast<int>(split.samples);
  out.ts = ts;
  return out;
}
}  // namespace

const std::vector<std::string>& continuous_forms() {
  static const std::vector<std::string> forms = {"fopdt", "sopdt", "ipdt", "tf"};
  return forms;
}

namespace {
ParamDecl gain_decl(std::optional<double> def, std::string doc = "steady-state gain K ≠ 0") {
  return ParamDecl::number("gain", def).written("K").describe(std::move(doc));
}
ParamDecl theta_decl() {
  return ParamDecl::number("theta", 0.0).at_least(0.0).in_unit("s").written("θ").describe(
      "dead time θ; need not be a whole number of samples");
}
ParamDecl time_constant(std::string name, std::string symbol, std::optional<double> def, std::string doc) {
  return ParamDecl::number(std::move(name), def).in_unit("s").written(std::move(symbol)).describe(std::move(doc));
}
}  // namespace

// Each form's examples (ParamDecl::example) make a plant that check-plugin
// can build as it stands: a lag-dominant process with a dead time of a few samples.
std::vector<ParamDecl> continuous_form_parameters(std::string_view form) {
  if (form == "fopdt")
    return {gain_decl(std::nullopt).for_example(2.0),
            time_constant("tau", "τ", std::nullopt, "time constant τ ≠ 0 (τ < 0: unstable)").for_example(10.0),
            theta_decl().for_example(7.5)};
  if (form == "sopdt")
    return {gain_decl(std::nullopt).for_example(1.0),
            time_constant("tau1", "τ1", 0.0, "first time constant (0: use zeta and omega_n)"),
            time_constant("tau2", "τ2", 0.0, "second time constant"),
            ParamDecl::number("zeta", 0.0).at_least(0.0).written("ζ").describe(
                "damping ratio ζ of the form K ωn² / (s² + 2ζωn s + ωn²)").for_example(0.5),
            ParamDecl::number("omega_n", 0.0).at_least(0.0).in_unit("rad/s").written("ω_n").describe(
                "natural frequency ωn (0: use tau1 and tau2)").for_example(0.3),
            theta_decl().for_example(2.5)};
  if (form == "ipdt")
    return {gain_decl(std::nullopt, "gain K ≠ 0 of the integrator: the rate of change of y per unit of u, per second")
                .for_example(0.05),
            time_constant("tau", "τ", 0.0, "lag τ ≥ 0 of K e^(−θs)/(s(τs + 1)); 0: K e^(−θs)/s").at_least(0.0).for_example(2.0),
            theta_decl().for_example(4.2)};
  if (form == "tf")
    return {gain_decl(1.0, "K ≠ 0, multiplying N(s)/D(s)"),
            ParamDecl::number_list("num", std::vector<double>{1.0}, 1)
                .written("N")
                .describe("N(s) by its coefficients, highest power of s first: [n0, …, nm]"),
            ParamDecl::number_list("den", std::nullopt, 1)
                .written("D")
                .describe("D(s) by its coefficients, highest power of s first: [d0, …, dn], deg N ≤ deg D")
                .for_example(std::vector<double>{6.0, 5.0, 1.0}),
            theta_decl().for_example(1.3)};
  throw Error("unknown continuous model form '" + std::string(form) + "' (valid: fopdt, sopdt, ipdt, tf)");
}

ContinuousModel continuous_form_model(std::string_view form, const Params& p) {
  ContinuousModel m;
  m.gain = p.number("gain");
  m.dead_time = p.number("theta");
  if (form == "fopdt") {
    const double tau = p.number("tau");
    if (tau == 0.0) throw ParamError("tau", "the time constant τ must not be 0 (a process without lag is tf with den = [1])");
    m.den = {tau, 1.0};
    m.lags = {tau};
    m.lag_parameter = "tau";
  } else if (form == "sopdt") {
    const double t1 = p.number("tau1"), t2 = p.number("tau2"), zeta = p.number("zeta"), wn = p.number("omega_n");
    if (wn > 0.0) {
      if (t1 != 0.0 || t2 != 0.0)
        throw ParamError(t1 != 0.0 ? "tau1" : "tau2",
                         "give either tau1 and tau2, or zeta and omega_n (the underdamped form), not both");
      m.den = {1.0 / (wn * wn), 2.0 * zeta / wn, 1.0};
      m.lag_parameter = "omega_n";
    } else {
      if (zeta != 0.0) throw ParamError("omega_n", "zeta is given: the form K ωn²/(s² + 2ζωn s + ωn²) needs omega_n > 0");
      if (t1 == 0.0 || t2 == 0.0)
        throw ParamError(t1 == 0.0 ? "tau1" : "tau2",
                         "a second-order model needs two time constants τ1, τ2 ≠ 0, or zeta and omega_n > 0");
      m.den = {t1 * t2, t1 + t2, 1.0};
      m.lags = {t1, t2};
      m.lag_parameter = std::fabs(t1) <= std::fabs(t2) ? "tau1" : "tau2";  // the faster lag
    }
  } else if (form == "ipdt") {
    const double tau = p.number("tau");
    m.den = tau > 0.0 ? std::vector<double>{tau, 1.0, 0.0} : std::vector<double>{1.0, 0.0};
    m.lag_parameter = tau > 0.0 ? "tau" : "gain";
  } else if (form == "tf") {
    m.num = p.numbers("num");
    m.den = p.numbers("den");
  } else {
    throw Error("unknown continuous model form '" + std::string(form) + "' (valid: fopdt, sopdt, ipdt, tf)");
  }
  m.validate();
  return m;
}

}  // namespace delaylab
