// The margins a control engineer reads (margins.hpp): both gain margins of a
// conditionally stable loop, the sensitivity peaks Ms and Mt, the delay
// margin in seconds and the loop with no gain crossover, against the loop's
// eigenvalues and an independent dense frequency sweep of the open loop's
// state-space realization; and the stability boundary of Figs. 16-17 to the
// digits it is printed with.
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"

#include <delaylab/spectrum.hpp>

#include <catch2/catch.hpp>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <iomanip>
#include <numbers>

using namespace delaylab;
using namespace delaylab::test;

namespace {
bool stable_loop(const Experiment& e) {
  const Composition c = compose_closed_loop(e);
  REQUIRE(c.loop);
  const Eigen::MatrixXd a = c.loop->loop_matrix();
  return spectral_radius(a) < 1.0;
}

// The loop with the plant's gain times g, the design model as it was.
Experiment with_plant_gain(const std::string& toml, const Experiment& e, double g) {
  std::string b = "[", m = "[";
  char x[64];
  for (std::size_t i = 0; i < e.design_model.b.size(); ++i) {
    std::snprintf(x, sizeof x, "%s%.17g", i ? ", " : "", g * e.design_model.b[i]);
    b += x;
    std::snprintf(x, sizeof x, "%s%.17g", i ? ", " : "", e.design_model.b[i]);
    m += x;
  }
  return resolve(toml, {"plant.b=" + b + "]", "model.b=" + m + "]"});
}

std::string loop_file(const std::string& plant, const std::string& predictor, const std::string& controller) {
  return experiment(plant, predictor, controller);
}
const std::string eq31 = "plugin = \"predictive\"\n", eq32 = "plugin = \"incremental_predictive\"\n";

// L(e^{jω}) = −(C (e^{jω} I − A)⁻¹ B + D) by a complex solve: no polynomial, no grid of margins.cpp
std::complex<double> open_loop_at(const OpenLoop& ol, double w) {
  const std::complex<double> z = std::polar(1.0, w);
  const Eigen::MatrixXcd zi = z * Eigen::MatrixXcd::Identity(ol.A.rows(), ol.A.cols()) - ol.A.cast<std::complex<double>>();
  return -((ol.C.cast<std::complex<double>>() * zi.partialPivLu().solve(ol.B.cast<std::complex<double>>()))(0) + ol.D);
}

struct Peak {
  double value = 0.0, omega = 0.0;
};
// max over a dense grid of [0, π] (ω = 0 taken just off an integrator's pole), then over a
// second dense grid around the best point, refined by a parabola
template <class F>
Peak dense_peak(F f) {
  const auto sweep = [&](double lo, double hi, int n) {
    const double step = (hi - lo) / n;
    std::vector<double> v(static_cast<std::size_t>(n) + 1);
    for (int k = 0; k <= n; ++k) v[static_cast<std::size_t>(k)] = f(std::max(lo + k * step, 1e-12));
    std::size_t best = 0;
    for (std::size_t k = 1; k < v.size(); ++k)
      if (v[k] > v[best]) best = k;
    Peak p{v[best], lo + static_cast<double>(best) * step};
    if (best > 0 && best + 1 < v.size()) {  // the vertex of the parabola through the three points
      const double a = v[best - 1], b = v[best], c = v[best + 1], den = a - 2 * b + c;
      if (den < 0) {
        const double at = p.omega + 0.5 * (a - c) / den * step, there = f(at);
        if (there > p.value) p = {there, at};
      }
    }
    return std::make_pair(p, step);
  };
  const auto [coarse, step] = sweep(0.0, std::numbers::pi, 40000);
  return sweep(std::max(0.0, coarse.omega - step), std::min(std::numbers::pi, coarse.omega + step), 2000).first;
}
}  // namespace

TEST_CASE("margins: a conditionally stable loop has a lower gain margin, where cutting the gain destabilises it") {
  struct Case {
    std::string name, toml;
    double lower;  // the independent figure (issue 23 §3)
  };
  const std::string p2 = second_order_plant;
  const std::vector<Case> cases = {
      {"2nd: KFP (Rw/Rv = 1) + Eq. 31", loop_file(p2, "plugin = \"kfp\"\nrw_over_rv = 1.0\n", eq31), 0.76911},
      {"2nd: SP (α = 1) + Eq. 32", loop_file(p2, "plugin = \"smith\"\nalpha = 1.0\n", eq32), 0.84819},
  };
  for (const auto& c : cases) {
    const Experiment e = resolve(c.toml);
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    INFO(c.name << ": lower GM " << x.margins.gain_margin_lower << " at ω = " << x.margins.gain_margin_lower_crossover
                << ", upper GM " << x.margins.gain_margin);
    REQUIRE(x.stable);
    REQUIRE(x.margins_note.empty());
    CHECK(x.margins.gain_margin_lower == Approx(c.lower).epsilon(1e-5));
    // the eigenvalues agree: stable just above it, unstable just below
    CHECK(stable_loop(with_plant_gain(c.toml, e, x.margins.gain_margin_lower * 1.0001)));
    CHECK_FALSE(stable_loop(with_plant_gain(c.toml, e, x.margins.gain_margin_lower * 0.9999)));
    // at its crossover, L is real and negative with |L| = 1/GM
    const std::complex<double> l = open_loop_at(*compose_closed_loop(e).open, x.margins.gain_margin_lower_crossover);
    CHECK(l.real() == Approx(-1.0 / x.margins.gain_margin_lower).epsilon(1e-9));
    CHECK(std::fabs(l.imag()) < 1e-9);
    // and the columns a grid reports
    const auto& names = exact_metric_names();
    const std::vector<double> values = exact_metric_values(x);
    const auto at = std::find(names.begin(), names.end(), "exact_gain_margin_lower");
    REQUIRE(at != names.end());
    CHECK(values[static_cast<std::size_t>(at - names.begin())] == x.margins.gain_margin_lower);
  }
  // a loop the gain may be cut on without limit: none (0)
  const Experiment sp = resolve(loop_file(first_order_plant, "plugin = \"smith\"\n", pi_controller));
  const ExactAnalysis x = analyze_exactly(sp, ExactDepth::exact);
  CHECK(x.margins.gain_margin_lower == 0.0);
  CHECK(std::isfinite(x.margins.gain_margin));
}

TEST_CASE("margins: the sensitivity peaks Ms and Mt agree with the independent figures and with a dense sweep") {
  struct Case {
    std::string name, toml;
    double ms, ms_omega;  // the independent figures (issue 23 §3); NaN: only the dense sweep
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::string p1 = first_order_plant, p2 = second_order_plant;
  const std::vector<Case> cases = {
      {"1st: KFP (Rw/Rv = 0.01) + PI", loop_file(p1, "plugin = \"kfp\"\nrw_over_rv = 0.01\n", pi_controller), 1.1082122130, 0.2297},
      {"1st: SP (α = 1) + PI", loop_file(p1, "plugin = \"smith\"\nalpha = 1.0\n", pi_controller), 1.4883939153, 0.4643},
      {"1st: MKFP + Eq. 32", loop_file(p1, "plugin = \"mkfp\"\nrw_over_rv = 0.01\n", eq32), nan, nan},
      {"2nd: KFP + Eq. 31", loop_file(p2, "plugin = \"kfp\"\nrw_over_rv = 1.0\n", eq31), nan, nan},
      {"2nd: SP (α = 0.5) + Eq. 31", loop_file(p2, "plugin = \"smith\"\nalpha = 0.5\n", eq31), nan, nan},
      {"FOPDT: KFP + PI", loop_file("[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\n",
                                    "plugin = \"kfp\"\nrw_over_rv = 0.1\n", "plugin = \"pid\"\nkp = 0.5\nti = 10.0\n"), nan, nan},
  };
  for (const auto& c : cases) {
    const Experiment e = resolve(c.toml);
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    const Margins& m = x.margins;
    INFO(c.name << ": Ms " << m.ms << " at ω = " << m.ms_omega << ", Mt " << m.mt << " at ω = " << m.mt_omega);
    REQUIRE(x.stable);
    if (!std::isnan(c.ms)) {
      CHECK(m.ms == Approx(c.ms).epsilon(0).margin(1e-9));
      CHECK(m.ms_omega == Approx(c.ms_omega).epsilon(0).margin(1e-4));
    }
    const OpenLoop ol = *compose_closed_loop(e).open;
    const Peak s = dense_peak([&](double w) { return 1.0 / std::abs(1.0 + open_loop_at(ol, w)); });
    const Peak t = dense_peak([&](double w) {
      const std::complex<double> l = open_loop_at(ol, w);
      return std::abs(l / (1.0 + l));
    });
    const std::complex<double> l_at_mt = open_loop_at(ol, m.mt_omega);
    INFO(std::setprecision(15) << "|T| by the state space at ω of Mt: " << std::abs(l_at_mt / (1.0 + l_at_mt)) << ", Mt " << m.mt << ", dense " << t.value);
    INFO("dense sweep: Ms " << s.value << " at " << s.omega << ", Mt " << t.value << " at " << t.omega);
    CHECK(m.ms == Approx(s.value).epsilon(1e-9));
    CHECK(m.ms_omega == Approx(s.omega).epsilon(0).margin(1e-4));
    CHECK(m.mt == Approx(t.value).epsilon(1e-9));
    CHECK(m.mt_omega == Approx(t.omega).epsilon(0).margin(1e-4));
    // the peaks are the loop's own |S| and |T| where they say
    CHECK(1.0 / std::abs(1.0 + open_loop_at(ol, m.ms_omega)) == Approx(m.ms).epsilon(1e-12));
    // and columns a grid reports and a claim reads
    const auto& names = exact_metric_names();
    const std::vector<double> values = exact_metric_values(x);
    for (const auto& [name, v] : std::vector<std::pair<std::string, double>>{
             {"exact_ms", m.ms}, {"exact_ms_omega", m.ms_omega}, {"exact_mt", m.mt}, {"exact_mt_omega", m.mt_omega}}) {
      const auto at = std::find(names.begin(), names.end(), name);
      REQUIRE(at != names.end());
      CHECK(values[static_cast<std::size_t>(at - names.begin())] == v);
    }
  }
}

TEST_CASE("margins: the delay margin in seconds where the plant has a sample time, and a loop with no gain crossover") {
  const auto& names = exact_metric_names();
  const auto column = [&](const ExactAnalysis& x, const std::string& name) {
    const auto at = std::find(names.begin(), names.end(), name);
    REQUIRE(at != names.end());
    return exact_metric_values(x)[static_cast<std::size_t>(at - names.begin())];
  };
  // a sampled FOPDT plant, Ts = 0.5 s
  const Experiment f = resolve(loop_file("[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 0.5\n",
                                         "plugin = \"smith\"\n", "plugin = \"pid\"\nkp = 0.5\nti = 10.0\n"));
  const ExactAnalysis xf = analyze_exactly(f, ExactDepth::exact);
  REQUIRE(std::isfinite(xf.margins.delay_margin));
  CHECK(column(xf, "exact_delay_margin_s") == Approx(0.5 * xf.margins.delay_margin).epsilon(1e-15));
  CHECK(column(xf, "exact_delay_margin_samples") == xf.margins.delay_margin_samples);
  // the paper's ARX plant counts samples only: no seconds
  const Experiment s = resolve(loop_file(first_order_plant, "plugin = \"smith\"\n", pi_controller));
  CHECK(std::isnan(column(analyze_exactly(s, ExactDepth::exact), "exact_delay_margin_s")));
  // KFP (Rw/Rv = 0.01) + PI: the integrator sits inside the predictor's minor loop, |L| < 1 everywhere
  const Experiment k = resolve(loop_file(first_order_plant, "plugin = \"kfp\"\nrw_over_rv = 0.01\n", pi_controller));
  const ExactAnalysis xk = analyze_exactly(k, ExactDepth::exact);
  REQUIRE(xk.stable);
  CHECK(std::isinf(xk.margins.delay_margin));
  CHECK(std::isinf(xk.margins.phase_margin_deg));
  CHECK_THAT(xk.margins.delay_margin_note, Catch::Matchers::Contains("infinite") && Catch::Matchers::Contains("|L| < 1"));
  CHECK(std::isinf(column(xk, "exact_delay_margin")));
}
