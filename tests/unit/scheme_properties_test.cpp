// Properties of the issue-26 schemes on the Åström–Hägglund process batch
// (experiments/batch/astrom-hagglund-batch.toml): where two schemes are the
// same loop their exact figures agree to rounding, and where a scheme is not
// defined it says so, naming the member and the reason.
#include "cli_support.hpp"
#include "test_support.hpp"

#include "exact.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <iomanip>
#include <limits>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

struct Member {
  std::string label, plant;
};

// The batch's members, as its [[grid.plant]] entries give them (Ts = 0.1 s).
const std::vector<Member>& batch() {
  static const std::vector<Member> members = {
      {"FO-T0.1", "plugin = \"fopdt\"\ngain = 1.0\ntau = 0.1\ntheta = 1.0\nts = 0.1\n"},
      {"FO-T1", "plugin = \"fopdt\"\ngain = 1.0\ntau = 1.0\ntheta = 1.0\nts = 0.1\n"},
      {"FO-T10", "plugin = \"fopdt\"\ngain = 1.0\ntau = 10.0\ntheta = 1.0\nts = 0.1\n"},
      {"SO-T0.1", "plugin = \"sopdt\"\ngain = 1.0\ntau1 = 0.1\ntau2 = 0.1\ntheta = 1.0\nts = 0.1\n"},
      {"SO-T1", "plugin = \"sopdt\"\ngain = 1.0\ntau1 = 1.0\ntau2 = 1.0\ntheta = 1.0\nts = 0.1\n"},
      {"SO-T10", "plugin = \"sopdt\"\ngain = 1.0\ntau1 = 10.0\ntau2 = 10.0\ntheta = 1.0\nts = 0.1\n"},
      {"LAG-n3", "plugin = \"tf\"\nden = [1.0, 3.0, 3.0, 1.0]\nts = 0.1\n"},
      {"LAG-n4", "plugin = \"tf\"\nden = [1.0, 4.0, 6.0, 4.0, 1.0]\nts = 0.1\n"},
      {"LAG-n8", "plugin = \"tf\"\nden = [1.0, 8.0, 28.0, 56.0, 70.0, 56.0, 28.0, 8.0, 1.0]\nts = 0.1\n"},
      {"NMP-a0.2", "plugin = \"tf\"\nnum = [-0.2, 1.0]\nden = [1.0, 3.0, 3.0, 1.0]\nts = 0.1\n"},
      {"NMP-a0.5", "plugin = \"tf\"\nnum = [-0.5, 1.0]\nden = [1.0, 3.0, 3.0, 1.0]\nts = 0.1\n"},
      {"NMP-a1", "plugin = \"tf\"\nnum = [-1.0, 1.0]\nden = [1.0, 3.0, 3.0, 1.0]\nts = 0.1\n"},
      {"INT-T0.1", "plugin = \"ipdt\"\ngain = 1.0\ntau = 0.1\ntheta = 1.0\nts = 0.1\n"},
      {"INT-T1", "plugin = \"ipdt\"\ngain = 1.0\ntau = 1.0\ntheta = 1.0\nts = 0.1\n"},
      {"OSC-z0.5", "plugin = \"tf\"\nden = [1.0, 2.0, 2.0, 1.0]\nts = 0.1\n"},
      {"OSC-z0.8", "plugin = \"tf\"\nden = [1.0, 2.6, 2.6, 1.0]\nts = 0.1\n"},
  };
  return members;
}

bool integrating(const Member& m) { return m.label.rfind("INT", 0) == 0; }

std::string batch_experiment(const Member& m, const std::string& predictor, const std::string& controller,
                             const std::string& rest = "") {
  return "[experiment]\nname = \"t\"\nhorizon_s = 150.0\nmethod = \"exact\"\n[plant]\n" + m.plant + "[predictor]\n" +
         predictor + "[controller]\n" + controller + rest;
}


}  // namespace

TEST_CASE("batch: filtered_smith (lambda) is smith (alpha = 1 - lambda) on stable members, to 1e-9") {
  // On a model without roots at or outside the unit circle the design's condition set is q = 1 alone, so
  // F_r = (1 − λ)/(1 − λq⁻¹), the Smith predictor's exponential filter with α = 1 − λ (convention 8),
  // whatever the order of the plant and also without dead time (d = 0, the lags, the non-minimum-phase and
  // oscillatory members, where filtered_smith once read ŷ(t|t) = y(t) and ignored λ): the same loop, the
  // same numbers, to 1e-9. Except where double precision cannot give them: the high-order lags' design
  // models have 4 and 8 roots of A(q⁻¹) at 0.905, which each predictor's realization carries in another
  // form (the Smith predictor runs G_p and G_m, filtered_smith the one difference equation over A_s), and a
  // root of multiplicity m moves by ε^(1/m) under rounding: LAG-n4 agrees to 1e-8 (2.7e-9 at worst, its
  // phase margin at λ = 0.9), LAG-n8 to 5e-3 (1.6e-3 at worst, its delay margin at λ = 0.9).
  // On the integrating members they are different predictors (F_r also cancels the integrator), and the
  // Smith predictor is not internally stable.
  const std::string pi = "plugin = \"pid\"\nkp = 0.3\nti_s = 3.0\n";
  const std::string load = "[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n";
  for (const Member& m : batch()) {
    const double tolerance = m.label == "LAG-n8" ? 5e-3 : m.label == "LAG-n4" ? 1e-8 : 1e-9;
    for (double lambda : {0.0, 0.5, 0.9}) {
      const ExactAnalysis fs = analyze_exactly(
          resolve(batch_experiment(m, "plugin = \"filtered_smith\"\nlambda = " + std::to_string(lambda) + "\n", pi, load)),
          ExactDepth::exact);
      const ExactAnalysis sp = analyze_exactly(
          resolve(batch_experiment(m, "plugin = \"smith\"\nalpha = " + std::to_string(1.0 - lambda) + "\n", pi, load)),
          ExactDepth::exact);
      REQUIRE(fs.linear());
      REQUIRE(sp.linear());
      if (integrating(m)) {
        INFO(m.label);
        CHECK(fs.stable);
        CHECK_FALSE(sp.stable);  // the open-loop model's integrator: not internally stable
        continue;
      }
      REQUIRE(fs.stable == sp.stable);
      if (!fs.stable) continue;
      const std::vector<std::pair<const char*, std::pair<double, double>>> figures = {
          {"Ms", {fs.margins.ms, sp.margins.ms}},
          {"Mt", {fs.margins.mt, sp.margins.mt}},
          {"gain margin", {fs.margins.gain_margin, sp.margins.gain_margin}},
          {"lower gain margin", {fs.margins.gain_margin_lower, sp.margins.gain_margin_lower}},
          {"phase margin", {fs.margins.phase_margin_deg, sp.margins.phase_margin_deg}},
          {"delay margin", {fs.margins.delay_margin, sp.margins.delay_margin}},
          {"var(e)", {fs.variance[ClosedLoop::e], sp.variance[ClosedLoop::e]}},
          {"var(u)", {fs.variance[ClosedLoop::u], sp.variance[ClosedLoop::u]}}};
      for (const auto& [name, pair] : figures) {
        const auto [a, b] = pair;
        // a figure neither could compute (LAG-n8's variances: its Lyapunov equation is as far out of reach)
        // agrees; an infinite one must be infinite in both
        const double rel = std::isnan(a) || std::isnan(b)   ? (std::isnan(a) && std::isnan(b) ? 0.0 : 1.0)
                           : std::isinf(a) || std::isinf(b) ? (a == b ? 0.0 : 1.0)
                                                            : std::fabs(a - b) / std::max(1.0, std::fabs(b));
        INFO(m.label << ", λ = " << lambda << ": " << name << " " << std::setprecision(15) << a << " vs " << b
                     << ", relative difference " << rel);
        CHECK(rel <= tolerance);
      }
    }
  }
}

namespace {

const std::string first_order_d0 =
    "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 0\ndisturbance_gain = 0.9329\n";
const std::vector<double> lambda_sweep = {0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0};

struct Tradeoff {
  double var_e, var_du;
};

Tradeoff gpc_tradeoff(const std::string& plant, const std::string& predictor, const std::string& gpc, double lambda) {
  const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 2000\n" + plant + "[predictor]\n" + predictor +
                               "[controller]\nplugin = \"gpc\"\n" + gpc + "lambda = " + std::to_string(lambda) +
                               "\n[[disturbance]]\nplugin = \"random_walk\"\nvariance = 0.01\n");
  const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
  REQUIRE(x.linear());
  REQUIRE(x.stable);
  return {x.variance[ClosedLoop::e], x.variance[ClosedLoop::du]};
}

}  // namespace

TEST_CASE("gpc: on a CARIMA prediction, var(du) falls and var(e) rises with lambda, from 0") {
  // GPC extends p(t) = ŷ(t+d|t) with the CARIMA model A Δp(t+1) = B' Δu(t) + T ε(t+1) (T = 1 here) and,
  // at each sample, trades the square of p's predicted error against λ Δu². The trade-off is monotone when p
  // really is such an output, for then λ = 0 is the minimum-variance law of p and e differs from p's error by
  // a term no controller changes and independent of it. ξ a random walk through c/A (convention 6) makes
  // the output disturbance D = c ε/(AΔ), CARIMA with T = 1, and p is a CARIMA output
  //   - with d = 0 and no predictor: p(t) = y(t); then var(e) at λ = 0 is the one-step minimum c²σ²;
  //   - with any d and the Smith predictor (α = 1): p(t) = G_p u(t) + D(t), the d = 0 loop delayed, so its
  //     var(Δu) is the d = 0 loop's, to rounding.
  const double sigma2 = 0.01, c = 0.9329;
  const std::string first_order_d3 = first_order_plant;
  double last_e0 = 0.0, last_e3 = 0.0, last_du = std::numeric_limits<double>::infinity();
  for (double lambda : lambda_sweep) {
    const Tradeoff d0 = gpc_tradeoff(first_order_d0, "plugin = \"none\"\n", "", lambda);
    const Tradeoff d3 = gpc_tradeoff(first_order_d3, "plugin = \"smith\"\n", "", lambda);
    INFO("λ = " << lambda << ": d = 0 var(e) " << d0.var_e << ", var(Δu) " << d0.var_du << "; d = 3 (smith) var(e) "
                << d3.var_e << ", var(Δu) " << d3.var_du);
    if (lambda == 0.0) CHECK(std::fabs(d0.var_e - c * c * sigma2) <= 1e-9 * c * c * sigma2);
    CHECK(std::fabs(d3.var_du - d0.var_du) <= 1e-9 * d0.var_du);
    CHECK(d0.var_e > last_e0);
    CHECK(d3.var_e > last_e3);
    CHECK(d0.var_du < last_du);
    last_e0 = d0.var_e, last_e3 = d3.var_e, last_du = d0.var_du;
  }
  // and with longer horizons on the d = 0 loop (n2 = 5, nu = 1 and nu = 2)
  for (const char* horizons : {"n2 = 5\n", "n2 = 5\nnu = 2\n"}) {
    double e = 0.0, du = std::numeric_limits<double>::infinity();
    for (double lambda : lambda_sweep) {
      const Tradeoff t = gpc_tradeoff(first_order_d0, "plugin = \"none\"\n", horizons, lambda);
      INFO(horizons << "λ = " << lambda << ": var(e) " << t.var_e << ", var(Δu) " << t.var_du);
      CHECK(t.var_e > e);
      CHECK(t.var_du < du);
      e = t.var_e, du = t.var_du;
    }
  }
}

TEST_CASE("gpc: on the MKFP prediction var(e) first falls with lambda, then rises") {
  // The MKFP's p(t) = ŷ(t+d|t) moves by the filter's gain times each innovation, a coloured term that is not
  // the CARIMA model's T ε: at λ = 0 GPC's deadbeat step passes it into Δu (var(Δu) 27 times the Smith
  // predictor's) and into e, so a little move weight lowers var(e) before the usual trade-off sets in. The
  // same MKFP nearly optimal for this disturbance (Rw/Rv = 10⁴) shows it: var(e) at λ = 0.01 is below var(e)
  // at λ = 0, and from there on it rises; var(Δu) falls throughout.
  const std::string mkfp = "plugin = \"mkfp\"\nrw_over_rv = 10000\n";
  const Tradeoff at0 = gpc_tradeoff(first_order_plant, mkfp, "", 0.0);
  const Tradeoff at001 = gpc_tradeoff(first_order_plant, mkfp, "", 0.01);
  INFO("λ = 0: var(e) " << at0.var_e << ", λ = 0.01: var(e) " << at001.var_e);
  CHECK(at001.var_e < 0.9 * at0.var_e);
  double last_e = at001.var_e, last_du = at001.var_du;
  for (double lambda : {0.03, 0.1, 0.3, 1.0, 3.0, 10.0}) {
    const Tradeoff t = gpc_tradeoff(first_order_plant, mkfp, "", lambda);
    INFO("λ = " << lambda << ": var(e) " << t.var_e << ", var(Δu) " << t.var_du);
    CHECK(t.var_e > last_e);
    CHECK(t.var_du < last_du);
    last_e = t.var_e, last_du = t.var_du;
  }
  CHECK(at0.var_du > at001.var_du);
}

TEST_CASE("batch: lqg is stable on every member but LAG-n8, which it refuses, saying why") {
  // LAG-n8 is (s + 1)⁻⁸ at Ts = 0.1 s: eight roots of A(q⁻¹) at 0.905, so the impulse response of 1/A
  // peaks at 2.2·10⁶ and the LQ Riccati solution in the design model's states spans more orders of
  // magnitude than double precision resolves. Every other member is designed and its loop is stable.
  const std::string mkfp = "plugin = \"mkfp\"\nrw_over_rv = 1.0\n";
  const std::string load = "[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n";
  for (const Member& m : batch()) {
    for (const std::string lqg : {"plugin = \"lqg\"\nrho = 0.01\n", "plugin = \"lqg\"\nrho = 0.0\nrho_du = 0.01\n"}) {
      INFO(m.label << ": " << lqg);
      const std::string toml = batch_experiment(m, mkfp, lqg, load);
      if (m.label == "LAG-n8") {
        try {
          resolve(toml);
          FAIL("LQG on LAG-n8 was accepted");
        } catch (const std::exception& e) {
          const std::string what = e.what();
          INFO(what);
          CHECK(what.find("not computable in double precision") != std::string::npos);
          CHECK(what.find("the roots of A(q⁻¹) cluster") != std::string::npos);
        }
        continue;
      }
      const ExactAnalysis x = analyze_exactly(resolve(toml), ExactDepth::exact);
      REQUIRE(x.linear());
      CHECK(x.stable);
    }
  }
}

TEST_CASE("batch: a grid of lqg over the batch is refused, naming LAG-n8 and the reason") {
  std::string grid = "[experiment]\nname = \"lqg-batch\"\nhorizon_s = 150.0\nmethod = \"exact\"\n[plant]\n" +
                     batch().front().plant + "[predictor]\nplugin = \"mkfp\"\n[controller]\nplugin = \"lqg\"\nrho = 0.01\n";
  for (const Member& m : batch()) grid += "[[grid.plant]]\nlabel = \"" + m.label + "\"\n" + m.plant;
  const Scratch s("lqg_batch_grid");
  s.write("lqg-batch.toml", grid);
  const CliResult r = run_cli(s, "validate '" + (s.dir / "lqg-batch.toml").string() + "'");
  INFO(r.err);
  CHECK(r.code == 2);
  CHECK(r.err.find("\"plant\":\"LAG-n8\"") != std::string::npos);
  CHECK(r.err.find("not computable in double precision") != std::string::npos);
  CHECK(r.err.find("controller.rho") != std::string::npos);
}
