#include "margins.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/innovation.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <tuple>
#include <utility>
#include <vector>

namespace delaylab {

namespace {
constexpr double pi = std::numbers::pi;

// The crossover of f's sign in [lo, hi] (f(lo), f(hi) of opposite signs), by bisection.
template <class F>
double bisect(F f, double lo, double hi) {
  double flo = f(lo);
  for (int i = 0; i < 48; ++i) {  // 2^-48 of a grid step
    const double mid = 0.5 * (lo + hi), fm = f(mid);
    if ((fm < 0) == (flo < 0))
      lo = mid, flo = fm;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

// ω from 1e-6 to π: log-spaced for slow loops, linear for the rest, sorted
std::vector<double> frequency_grid() {
  std::vector<double> w;
  constexpr int count = 192;  // 384 points: crossovers closer than the spacing are not resolved
  for (int k = 0; k < count; ++k) w.push_back(std::pow(10.0, -6.0 + 6.0 * k / (count - 1)) * pi);
  for (int k = 1; k <= count; ++k) w.push_back(pi * k / count);
  std::sort(w.begin(), w.end());
  w.erase(std::unique(w.begin(), w.end()), w.end());
  return w;
}

// p(e^{−jω}) by Horner in real arithmetic (std::complex's product guards
// against NaN and infinity, which costs here, where a scan evaluates 2000 times)
std::complex<double> at_unit_circle(const std::vector<double>& p, double c, double s) {
  // q⁻¹ = e^{−jω} = c + j s
  double re = 0.0, im = 0.0;
  for (auto it = p.rbegin(); it != p.rend(); ++it) {
    const double r = re * c - im * s + *it;
    im = re * s + im * c;
    re = r;
  }
  return {re, im};
}

// L(e^{jω}) = −(C (e^{jω} I − A)⁻¹ B + D) from the realization, on its
// Hessenberg form H = Qᵀ A Q (O(N²) a frequency): where the open loop's poles
// cluster near z = 1, its polynomials lose digits (2e-8 of |T| on the
// second-order plant), the state space does not. For the peaks' refinement.
class HessenbergLoop {
 public:
  explicit HessenbergLoop(const OpenLoop& open) : d_(open.D) {
    const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(open.A);
    h_ = hd.matrixH();
    const Eigen::MatrixXd q = hd.matrixQ();
    b_ = q.transpose() * open.B;
    c_ = open.C * q;
    m_.resize(static_cast<std::size_t>(h_.rows() * h_.rows()));
    x_.resize(static_cast<std::size_t>(h_.rows()));
  }
  std::complex<double> operator()(double w) const {
    using C = std::complex<double>;
    const Eigen::Index n = h_.rows();
    const C z = std::polar(1.0, w);
    // zI − H, row-major, in the workspace: no allocation a frequency
    C* m = m_.data();
    C* x = x_.data();
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) m[i * n + j] = -h_(i, j);
      m[i * n + i] += z;
      x[i] = b_(i);
    }
    for (Eigen::Index k = 0; k + 1 < n; ++k) {  // one subdiagonal: eliminate it, pivoting between rows k and k + 1
      C* rk = m + k * n;
      C* r1 = rk + n;
      if (std::norm(r1[k]) > std::norm(rk[k])) {
        for (Eigen::Index j = k; j < n; ++j) std::swap(rk[j], r1[j]);
        std::swap(x[k], x[k + 1]);
      }
      const C f = r1[k] / rk[k];
      for (Eigen::Index j = k + 1; j < n; ++j) r1[j] -= f * rk[j];
      x[k + 1] -= f * x[k];
    }
    C y = d_;
    for (Eigen::Index k = n - 1; k >= 0; --k) {
      C acc = x[k];
      for (Eigen::Index j = k + 1; j < n; ++j) acc -= m[k * n + j] * x[j];
      x[k] = acc / m[k * n + k];
      y += c_(k) * x[k];
    }
    return -y;
  }

 private:
  Eigen::MatrixXd h_;
  Eigen::VectorXd b_;
  Eigen::RowVectorXd c_;
  double d_;
  mutable std::vector<std::complex<double>> m_, x_;
};

// The maximum of f over [lo, hi] around a local maximum of the grid, by golden section.
template <class F>
std::pair<double, double> golden_maximum(F f, double lo, double hi) {
  constexpr double r = 0.6180339887498949;  // (√5 − 1)/2
  double x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo), f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 80 && hi - lo > 1e-11; ++i) {  // ω to 1e-11: the peak's value to rounding
    if (f1 < f2)
      lo = x1, x1 = x2, f1 = f2, x2 = lo + r * (hi - lo), f2 = f(x2);
    else
      hi = x2, x2 = x1, f2 = f1, x1 = hi - r * (hi - lo), f1 = f(x1);
  }
  return f1 < f2 ? std::make_pair(x2, f2) : std::make_pair(x1, f1);
}
}  // namespace

Margins loop_margins(const OpenLoop& open) {
  const FilterTransferFunction g = transfer_function_coefficients(open.A, open.B, open.C, open.D);
  const auto at = [&](double c, double s) {  // L at q⁻¹ = c + j s: −num/den
    const std::complex<double> n = at_unit_circle(g.num, c, s), d = at_unit_circle(g.den, c, s);
    const double dd = d.real() * d.real() + d.imag() * d.imag();
    return std::complex<double>(-(n.real() * d.real() + n.imag() * d.imag()) / dd,
                                -(n.imag() * d.real() - n.real() * d.imag()) / dd);
  };
  static const std::vector<double> grid = frequency_grid();
  static const std::vector<std::pair<double, double>> unit = [] {  // e^{−jω} on the grid
    std::vector<std::pair<double, double>> u;
    for (double w : frequency_grid()) u.emplace_back(std::cos(w), -std::sin(w));
    return u;
  }();
  // The polynomials are fast (O(N) a frequency) but can be wrong outright
  // where many poles cluster near z = 1 (a long dead time sampled fast, a
  // predictor that cancels the plant's poles): there their L differed from
  // the realization's by orders of magnitude and gave Ms < 1, which Bode's
  // sensitivity integral rules out. So they are checked against the
  // realization on every 16th frequency of the grid, and where they do not
  // hold to 1e-6 every value below comes from the realization.
  const HessenbergLoop accurate(open);
  bool polynomials_hold = true;
  for (std::size_t k = 0; k < grid.size() && polynomials_hold; k += 16) {
    const std::complex<double> exact = accurate(grid[k]), fast = at(unit[k].first, unit[k].second);
    if (std::isfinite(exact.real()) && std::isfinite(exact.imag()))
      polynomials_hold = std::abs(fast - exact) <= 1e-6 * std::max(1.0, std::abs(exact));
  }
  const auto loop = [&](double w) {  // L(e^{jω})
    return polynomials_hold ? at(std::cos(w), -std::sin(w)) : accurate(w);
  };
  const auto on_grid = [&](std::size_t k) {
    return polynomials_hold ? at(unit[k].first, unit[k].second) : accurate(grid[k]);
  };
  // |S|² and |T|² from the polynomials: 1 + L = (den − num)/den, so S = den/(den − num) and
  // T = −num/(den − num), finite where the open loop has its integrator (S = 0, T = 1 at ω = 0)
  const auto polynomial_sensitivities = [&](double w) {
    const double c = std::cos(w), s = -std::sin(w);
    const std::complex<double> n = at_unit_circle(g.num, c, s), d = at_unit_circle(g.den, c, s);
    const double dn = std::norm(d - n);
    return std::make_pair(std::norm(d) / dn, std::norm(n) / dn);
  };
  const auto accurate_sensitivities = [&](double x) {  // |S|², |T|²; the polynomials' where L is infinite (ω = 0)
    const std::complex<double> l = accurate(x);
    if (!std::isfinite(l.real()) || !std::isfinite(l.imag())) return polynomial_sensitivities(x);
    const double r = std::norm(1.0 + l);
    return std::make_pair(1.0 / r, std::norm(l) / r);
  };
  const auto sensitivities = [&](double w) {
    return polynomials_hold ? polynomial_sensitivities(w) : accurate_sensitivities(w);
  };
  Margins m;
  // a phase crossover at ω: the gain factor 1/|L| puts a closed-loop pole on the unit
  // circle there; above 1 it bounds the gain from above, below 1 from below
  const auto phase_crossover = [&](double w, std::complex<double> l) {
    if (!(l.real() < 0)) return;
    const double k = 1.0 / std::abs(l);
    if (k > 1.0 && k < m.gain_margin) m.gain_margin = k, m.phase_crossover = w;
    if (k < 1.0 && k > m.gain_margin_lower) m.gain_margin_lower = k, m.gain_margin_lower_crossover = w;
  };
  bool below_one = false, above_one = false;  // |L| on the grid, for a loop with no gain crossover
  std::complex<double> prev = on_grid(0);
  for (std::size_t k = 1; k < grid.size(); ++k) {
    const double w0 = grid[k - 1], w1 = grid[k];
    const std::complex<double> cur = on_grid(k);
    if (!std::isfinite(cur.real()) || !std::isfinite(cur.imag()))
      throw Error("margins: the loop broken at the plant input has a pole on the unit circle at ω ≈ " +
                  std::to_string(w1) + " rad/sample");
    (std::norm(cur) < 1.0 ? below_one : above_one) = true;
    // gain crossover: |L| passes 1 (|L|² against 1: no hypot on the scan)
    if ((std::norm(prev) < 1.0) != (std::norm(cur) < 1.0)) {
      const double wc = bisect([&](double w) { return std::norm(loop(w)) - 1.0; }, w0, w1);
      double pm = 180.0 + std::arg(loop(wc)) * 180.0 / pi;  // (0, 360]
      if (pm > 180.0) pm -= 360.0;                           // (−180, 180]
      if (pm < m.phase_margin_deg) m.phase_margin_deg = pm, m.gain_crossover = wc;
      // a pole reaches the unit circle at ω = wc after an extra delay τ with ωτ = PM (mod 2π)
      const double tau = (pm > 0 ? pm : pm + 360.0) * pi / 180.0 / wc;
      m.delay_margin = std::min(m.delay_margin, tau);
    }
    // phase crossover: L crosses the negative real axis (where |L| is tiny
    // Im L may change sign many times by rounding, and those are not looked at)
    if ((prev.imag() < 0) != (cur.imag() < 0) && (prev.real() < 0 || cur.real() < 0) &&
        std::max(std::norm(prev), std::norm(cur)) > 1e-18) {
      const double wp = bisect([&](double w) { return loop(w).imag(); }, w0, w1);
      phase_crossover(wp, loop(wp));
    }
    prev = cur;
  }
  // ω = π and ω = 0: L is real there (at ω = 0 unless the open loop integrates,
  // its denominator then zero to rounding)
  phase_crossover(pi, loop(pi));
  double den_size = 0.0, den_at_1 = 0.0;
  for (double c : g.den) den_size += std::fabs(c), den_at_1 += c;
  if (std::fabs(den_at_1) > 1e-9 * den_size) phase_crossover(0.0, loop(0.0));
  if (std::isfinite(m.delay_margin)) m.delay_margin_samples = std::max(0.0, std::ceil(m.delay_margin) - 1.0);
  else
    m.delay_margin_note = std::string("infinite: ") + (above_one ? "|L| > 1" : "|L| < 1") +
                          " at every frequency (no gain crossover), so no extra delay puts a closed-loop pole on the "
                          "unit circle";

  // Ms and Mt: the largest local maxima of the grid (ω = 0 included) refined
  std::vector<double> w = {0.0};
  w.insert(w.end(), grid.begin(), grid.end());
  std::vector<double> s2(w.size()), t2(w.size());
  for (std::size_t k = 0; k < w.size(); ++k) std::tie(s2[k], t2[k]) = sensitivities(w[k]);
  const auto peak = [&](const std::vector<double>& v, bool of_s) {
    const auto fast = [&](double x) { const auto st = sensitivities(x); return of_s ? st.first : st.second; };
    const auto f = [&](double x) { const auto st = accurate_sensitivities(x); return of_s ? st.first : st.second; };
    const double top = *std::max_element(v.begin(), v.end());
    // each local maximum of the grid refined on the polynomials (cheap) ...
    struct Found {
      std::size_t k;
      double omega, value;
    };
    std::vector<Found> found;
    for (std::size_t k = 0; k < v.size(); ++k) {
      const bool local = (k == 0 || v[k] >= v[k - 1]) && (k + 1 == v.size() || v[k] >= v[k + 1]);
      if (!local || v[k] < 0.25 * top) continue;  // |S| at least half the grid's largest
      const auto r = golden_maximum(fast, w[k == 0 ? 0 : k - 1], w[std::min(k + 1, v.size() - 1)]);
      found.push_back(r.second > v[k] ? Found{k, r.first, r.second} : Found{k, w[k], v[k]});
    }
    double largest = 0.0;
    for (const auto& c : found) largest = std::max(largest, c.value);
    // ... and those the polynomials' rounding (≲ 1e-7) cannot tell from the largest, on the state
    // space: the vertex of the parabola through three points 1e-4 apart around it (its cubic
    // term moves the value by ~1e-16), the grid point itself first (a peak at ω = 0 or π stays there)
    std::pair<double, double> best{w.front(), -1.0};
    const auto consider = [&](double x, double value) {
      if (value > best.second * (1.0 + 1e-14) || best.second < 0) best = {x, value};
    };
    for (const auto& c : found) {
      if (c.value < largest * (1.0 - 1e-6)) continue;
      const double lo = w[c.k == 0 ? 0 : c.k - 1], hi = w[std::min(c.k + 1, v.size() - 1)];
      consider(w[c.k], f(w[c.k]));
      const double h = std::min(1e-4, 0.25 * (hi - lo));
      const double b = std::clamp(c.omega, lo + h, hi - h), a = b - h, e = b + h;
      const double fa = f(a), fb = f(b), fe = f(e);
      consider(a, fa), consider(b, fb), consider(e, fe);
      const double den = (b - a) * (fb - fe) - (b - e) * (fb - fa);
      if (den != 0.0) {
        const double x = b - 0.5 * ((b - a) * (b - a) * (fb - fe) - (b - e) * (b - e) * (fb - fa)) / den;
        if (x > lo && x < hi && (fa + fe - 2 * fb) < 0) consider(x, f(x));
      }
    }
    return std::make_pair(best.first, std::sqrt(best.second));
  };
  std::tie(m.ms_omega, m.ms) = peak(s2, true);
  std::tie(m.mt_omega, m.mt) = peak(t2, false);
  return m;
}

}  // namespace delaylab
