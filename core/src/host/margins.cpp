#include "margins.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/innovation.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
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
}  // namespace

Margins loop_margins(const OpenLoop& open) {
  const FilterTransferFunction g = transfer_function_coefficients(open.A, open.B, open.C, open.D);
  const auto at = [&](double c, double s) {  // L at q⁻¹ = c + j s: −num/den
    const std::complex<double> n = at_unit_circle(g.num, c, s), d = at_unit_circle(g.den, c, s);
    const double dd = d.real() * d.real() + d.imag() * d.imag();
    return std::complex<double>(-(n.real() * d.real() + n.imag() * d.imag()) / dd,
                                -(n.imag() * d.real() - n.real() * d.imag()) / dd);
  };
  const auto loop = [&](double w) { return at(std::cos(w), -std::sin(w)); };  // L(e^{jω})
  static const std::vector<double> grid = frequency_grid();
  static const std::vector<std::pair<double, double>> unit = [] {  // e^{−jω} on the grid
    std::vector<std::pair<double, double>> u;
    for (double w : frequency_grid()) u.emplace_back(std::cos(w), -std::sin(w));
    return u;
  }();
  Margins m;
  std::complex<double> prev = at(unit.front().first, unit.front().second);
  for (std::size_t k = 1; k < grid.size(); ++k) {
    const double w0 = grid[k - 1], w1 = grid[k];
    const std::complex<double> cur = at(unit[k].first, unit[k].second);
    if (!std::isfinite(cur.real()) || !std::isfinite(cur.imag()))
      throw Error("margins: the loop broken at the plant input has a pole on the unit circle at ω ≈ " +
                  std::to_string(w1) + " rad/sample");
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
    // phase crossover: L crosses the negative real axis, inside the unit
    // circle (the only crossings a gain margin is made of; where |L| is tiny
    // Im L may change sign many times by rounding, and those are not looked at)
    if ((prev.imag() < 0) != (cur.imag() < 0) && (prev.real() < 0 || cur.real() < 0) &&
        std::min(std::norm(prev), std::norm(cur)) < 1.0 && std::max(std::norm(prev), std::norm(cur)) > 1e-18) {
      const double wp = bisect([&](double w) { return loop(w).imag(); }, w0, w1);
      const std::complex<double> l = loop(wp);
      if (l.real() < 0 && std::abs(l) < 1.0 && 1.0 / std::abs(l) < m.gain_margin)
        m.gain_margin = 1.0 / std::abs(l), m.phase_crossover = wp;
    }
    prev = cur;
  }
  // ω = π: L is real there
  const std::complex<double> at_pi = loop(pi);
  if (at_pi.real() < 0 && std::abs(at_pi) < 1.0 && 1.0 / std::abs(at_pi) < m.gain_margin)
    m.gain_margin = 1.0 / std::abs(at_pi), m.phase_crossover = pi;
  if (std::isfinite(m.delay_margin)) m.delay_margin_samples = std::max(0.0, std::ceil(m.delay_margin) - 1.0);
  return m;
}

}  // namespace delaylab
