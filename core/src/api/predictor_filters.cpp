// The IMC and filtered Smith filters (<delaylab/predictor_filters.hpp>).
#include <delaylab/predictor_filters.hpp>

#include <delaylab/errors.hpp>
#include <delaylab/spectrum.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace delaylab {
namespace {

using Poly = std::vector<double>;

double largest(const Poly& p) {
  double m = 0.0;
  for (double c : p) m = std::max(m, std::abs(c));
  return m;
}

// Drops trailing coefficients that are exactly zero (a degree that is not there).
void drop_zeros(Poly& p) {
  while (p.size() > 1 && p.back() == 0.0) p.pop_back();
}

// (1 − λ q⁻¹)^k
Poly binomial_power(double lambda, int k) {
  Poly p{1.0};
  for (int i = 0; i < k; ++i) p = polynomial_product(p, {1.0, -lambda});
  return p;
}

Poly shifted(const Poly& p, int by) {  // q⁻ᵇʸ p
  Poly out(static_cast<std::size_t>(by), 0.0);
  out.insert(out.end(), p.begin(), p.end());
  return out;
}

// num = quotient × divisor + remainder, deg remainder < deg divisor, by
// division from the highest power: the roots (in q⁻¹) of every divisor used
// here are the smallest of the dividend's, which keeps this deflation stable.
struct Division {
  Poly quotient, remainder;
};
Division divide(Poly num, const Poly& divisor) {
  const std::size_t k = divisor.size() - 1;  // degree of the divisor
  if (num.size() <= k) {
    num.resize(std::max<std::size_t>(k, 1), 0.0);
    return {{0.0}, num};
  }
  Poly q(num.size() - k, 0.0);
  for (std::size_t i = num.size(); i-- > k;) {
    const double c = num[i] / divisor[k];
    q[i - k] = c;
    for (std::size_t j = 0; j <= k; ++j) num[i - k + j] -= c * divisor[j];
  }
  if (k == 0) return {q, {0.0}};
  num.resize(k);
  return {q, num};
}

// x with M x = rhs (k × k, Gaussian elimination with partial pivoting).
Poly solve(std::vector<Poly> m, Poly rhs) {
  const std::size_t k = rhs.size();
  for (std::size_t c = 0; c < k; ++c) {
    std::size_t pivot = c;
    for (std::size_t r = c + 1; r < k; ++r)
      if (std::abs(m[r][c]) > std::abs(m[pivot][c])) pivot = r;
    if (m[pivot][c] == 0.0) throw Error("filtered Smith design: singular interpolation system");
    std::swap(m[c], m[pivot]);
    std::swap(rhs[c], rhs[pivot]);
    for (std::size_t r = c + 1; r < k; ++r) {
      const double f = m[r][c] / m[c][c];
      for (std::size_t j = c; j < k; ++j) m[r][j] -= f * m[c][j];
      rhs[r] -= f * rhs[c];
    }
  }
  Poly x(k, 0.0);
  for (std::size_t c = k; c-- > 0;) {
    double acc = rhs[c];
    for (std::size_t j = c + 1; j < k; ++j) acc -= m[c][j] * x[j];
    x[c] = acc / m[c][c];
  }
  return x;
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// A = A_u A_s: the factor of the roots at or outside the unit circle (|q| ≥
// 1 − 1e-8: an integrator sampled is a root at 1 to rounding), then A / A_u.
// Roots within 1e-6 of q = 1 are taken as q = 1 exactly (repeated
// integrators come out of an eigensolver split by about √ε) when A_u so
// formed divides A.
struct Factors {
  Poly unstable, stable;
  std::vector<std::complex<double>> roots;  // of A_u
};
Factors factor_unstable(const Poly& a, bool snap) {
  Factors f;
  f.unstable = {1.0};
  for (std::complex<double> z : polynomial_roots(a)) {
    if (std::abs(z) < 1.0 - 1e-8) continue;
    if (snap && std::abs(z - 1.0) < 1e-6) z = 1.0;
    if (std::abs(z.imag()) <= 1e-12 * std::abs(z)) {
      f.unstable = polynomial_product(f.unstable, {1.0, -z.real()});
      f.roots.push_back(z.real());
    } else if (z.imag() > 0.0) {  // with its conjugate
      f.unstable = polynomial_product(f.unstable, {1.0, -2.0 * z.real(), std::norm(z)});
      f.roots.push_back(z);
      f.roots.push_back(std::conj(z));
    }
  }
  Division div = divide(a, f.unstable);
  if (largest(div.remainder) > 1e-9 * largest(a)) {
    if (snap) return factor_unstable(a, false);
    throw Error("filtered Smith design: A(q⁻¹) does not factor into its unstable and stable parts (remainder " +
                number(largest(div.remainder)) + ")");
  }
  f.stable = std::move(div.quotient);
  return f;
}

}  // namespace

std::vector<std::complex<double>> polynomial_roots(const std::vector<double>& p) {
  const int degree = static_cast<int>(p.size()) - 1;
  if (degree <= 0) return {};
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(degree, degree);
  for (int j = 0; j < degree; ++j) companion(0, j) = -p[static_cast<std::size_t>(j + 1)] / p[0];
  for (int i = 1; i < degree; ++i) companion(i, i - 1) = 1.0;
  return eigenvalues(companion);
}

std::vector<double> polynomial_product(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() || b.empty()) return {};
  Poly c(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}

FilterTransferFunction imc_filter(double lambda, int order) {
  if (!(lambda >= 0.0 && lambda < 1.0))
    throw ParamError("lambda", "the filter pole λ must be in [0, 1) (1 would never pass the model error), got " +
                                   number(lambda));
  if (order < 1) throw ParamError("order", "the filter order r must be an integer ≥ 1, got " + std::to_string(order));
  FilterTransferFunction tf;
  tf.num = {std::pow(1.0 - lambda, order)};
  tf.den = binomial_power(lambda, order);
  drop_zeros(tf.den);
  if (lambda != 0.0) tf.poles.assign(static_cast<std::size_t>(order), lambda);  // exactly, not by root finding
  return tf;
}

FilterTransferFunction rational_filter(std::vector<double> num, std::vector<double> den) {
  if (num.empty()) throw ParamError("filter_num", "the filter numerator needs at least one coefficient");
  if (den.empty()) throw ParamError("filter_den", "the filter denominator needs at least one coefficient");
  for (double c : num)
    if (!std::isfinite(c)) throw ParamError("filter_num", "coefficients must be finite");
  for (double c : den)
    if (!std::isfinite(c)) throw ParamError("filter_den", "coefficients must be finite");
  if (den[0] == 0.0)
    throw ParamError("filter_den", "the first coefficient (of q⁰) must not be 0: the filter would need y(t+1)");
  const double d0 = den[0];
  for (double& c : num) c /= d0;
  for (double& c : den) c /= d0;
  drop_zeros(den);
  FilterTransferFunction tf;
  tf.num = std::move(num);
  tf.den = std::move(den);
  tf.poles = polynomial_roots(tf.den);
  for (const auto& p : tf.poles)
    if (std::abs(p) >= 1.0)
      throw ParamError("filter_den", "the filter has a pole at " + number(p.real()) + (p.imag() < 0 ? "" : "+") +
                                         number(p.imag()) + "j, |q| = " + number(std::abs(p)) +
                                         " ≥ 1: it must be strictly inside the unit circle (a stable filter)");
  return tf;
}

FilteredSmithDesign filtered_smith_design(const ArxModel& model, double lambda, int horizon) {
  if (!(lambda >= 0.0 && lambda < 1.0))
    throw ParamError("lambda", "the filter pole λ must be in [0, 1), got " + number(lambda));
  model.validate();
  if (horizon < (model.delay == 0 ? 0 : 1) || horizon > model.delay)
    throw Error("filtered Smith design: horizon " + std::to_string(horizon) + " is not in 1 … d (0 for d = 0) = " +
                std::to_string(model.delay));
  Poly a{1.0};
  a.insert(a.end(), model.a.begin(), model.a.end());
  const Factors f = factor_unstable(a, true);

  FilteredSmithDesign out;
  out.horizon = horizon;
  out.unstable = f.unstable;
  out.stable = f.stable;
  out.cancelled_poles = f.roots;
  out.cancelled_poles.emplace_back(1.0);
  const Poly u = polynomial_product(f.unstable, {1.0, -1.0});  // U = A_u (1 − q⁻¹)
  const std::size_t k = u.size() - 1;
  const Poly fd = binomial_power(lambda, static_cast<int>(k));

  // q⁻ʲ mod U for j = h … h + k − 1: the columns of the map N ↦ q⁻ʰ N (mod U)
  auto times_w = [&](Poly& r) {  // r ← q⁻¹ r (mod U), deg r < k
    const double top = r[k - 1];
    for (std::size_t j = k - 1; j > 0; --j) r[j] = r[j - 1];
    r[0] = 0.0;
    for (std::size_t j = 0; j < k; ++j) r[j] -= top * u[j] / u[k];
  };
  Poly r(k, 0.0);
  r[0] = 1.0;
  for (int j = 0; j < horizon; ++j) times_w(r);
  std::vector<Poly> m(k, Poly(k, 0.0));
  for (std::size_t c = 0; c < k; ++c) {
    for (std::size_t row = 0; row < k; ++row) m[row][c] = r[row];
    times_w(r);
  }
  Poly rhs(k);  // (1 − λq⁻¹)^k mod U
  for (std::size_t j = 0; j < k; ++j) rhs[j] = fd[j] - fd[k] / u[k] * u[j];
  const Poly n = solve(m, rhs);

  Poly e = fd;  // (1 − λq⁻¹)^k − q⁻ʰ N, which U divides
  const Poly wn = shifted(n, horizon);
  e.resize(std::max(e.size(), wn.size()), 0.0);
  for (std::size_t j = 0; j < wn.size(); ++j) e[j] -= wn[j];
  Division div = divide(e, u);
  if (largest(div.remainder) > 1e-8 * std::max(1.0, largest(e)))
    throw Error("filtered Smith design: the prediction-error filter does not cancel the model's unstable poles "
                "(remainder " + number(largest(div.remainder)) + "); λ = " + number(lambda) + ", horizon " +
                std::to_string(horizon));
  out.quotient = std::move(div.quotient);

  out.filter.num = n;
  out.filter.den = fd;
  drop_zeros(out.filter.den);
  if (lambda != 0.0) out.filter.poles.assign(k, lambda);
  out.den = polynomial_product(f.stable, fd);
  drop_zeros(out.den);  // λ = 0: (1 − λq⁻¹)^k = 1
  Poly b = model.b_padded();
  out.u_num = shifted(polynomial_product(polynomial_product(b, {1.0, -1.0}), out.quotient), 1 + model.delay - horizon);
  out.y_num = polynomial_product(f.stable, n);
  return out;
}

}  // namespace delaylab
