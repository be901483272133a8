// The exact analysis (exact.hpp) against independent references: SLICOT's
// SB03MD for the Lyapunov equation, long Monte Carlo runs for the stationary
// variances and for the expected windowed metrics, long noise-free runs for
// the offsets, and the composed loop's eigenvalues with extra plant delay or
// gain for the margins.
#include "monte_carlo.hpp"
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"
#include "exact_cells.hpp"
#include "lyapunov.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include <delaylab/spectrum.hpp>

#include <catch2/catch.hpp>

#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <random>

using namespace delaylab;
using namespace delaylab::test;

#ifdef DELAYLAB_HAVE_SLICOT
extern "C" void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n,
                        double* a, const int* lda, double* u, const int* ldu, double* c, const int* ldc,
                        double* scale, double* sep, double* ferr, double* wr, double* wi, int* iwork, double* dwork,
                        const int* ldwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t);
namespace {
// SB03MD solves op(A)ᵀ X op(A) − X = scale·C; with op(A) = Aᵀ that is A X Aᵀ − X = −Q.
Eigen::MatrixXd slicot_lyapunov(const Eigen::MatrixXd& a_in, const Eigen::MatrixXd& q) {
  const int n = static_cast<int>(a_in.rows());
  Eigen::MatrixXd a = a_in, u(n, n), c = -q;
  std::vector<double> wr(n), wi(n), dwork(static_cast<std::size_t>(std::max(n * n, 3 * n) * 4 + 16));
  std::vector<int> iwork(static_cast<std::size_t>(n * n + 1));
  const int ldwork = static_cast<int>(dwork.size());
  double scale = 0, sep = 0, ferr = 0;
  int info = -1;
  sb03md_("D", "X", "N", "T", &n, a.data(), &n, u.data(), &n, c.data(), &n, &scale, &sep, &ferr, wr.data(),
          wi.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1, 1);
  REQUIRE(info == 0);
  return c / scale;
}
}  // namespace

TEST_CASE("the Lyapunov solver agrees with SLICOT SB03MD") {
  std::mt19937 gen(7);
  std::normal_distribution<double> normal;
  for (int n : {1, 3, 8, 20}) {
    for (double radius : {0.5, 0.95, 0.999}) {
      Eigen::MatrixXd a(n, n), b(n, 2);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) a(i, j) = normal(gen);
        b(i, 0) = normal(gen), b(i, 1) = normal(gen);
      }
      const double rho = spectral_radius(a);
      a *= radius / rho;
      const Eigen::MatrixXd q = b * b.transpose();
      const Eigen::MatrixXd ours = solve_discrete_lyapunov(a, q), ref = slicot_lyapunov(a, q);
      INFO("n = " << n << ", spectral radius " << radius);
      CHECK((ours - ref).norm() <= 1e-9 * ref.norm());
      CHECK((a * ours * a.transpose() + q - ours).norm() <= 1e-9 * ours.norm());
    }
  }
}
#endif

TEST_CASE("the Lyapunov solver refuses an unstable matrix") {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Identity(2, 2) * 1.01;
  CHECK_THROWS_AS(solve_discrete_lyapunov(a, Eigen::MatrixXd::Identity(2, 2)), Error);
}

namespace {
// The paper's loops with the noise of Figs. 3-7 (first order) and 10-12 (second order).
struct Loop {
  std::string name, toml;
};
std::vector<Loop> noisy_loops() {
  const std::string noise1 = "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n";
  const std::string noise2 = "process_noise_variance = 0.1\nmeasurement_noise_variance = 0.1\n";
  const std::string p1 = std::string(first_order_plant) + noise1, p2 = std::string(second_order_plant) + noise2;
  const std::string pi = "[controller]\n" + pi_controller;
  const std::string eq31 = "[controller]\nplugin = \"predictive\"\n";
  const std::string eq32 = "[controller]\nplugin = \"incremental_predictive\"\n";
  return {
      {"1st: SP + PI", p1 + "[predictor]\nplugin = \"smith\"\n" + pi},
      {"1st: SP(α = 0.3) + PI", p1 + "[predictor]\nplugin = \"smith\"\nalpha = 0.3\n" + pi},
      {"1st: KFP + PI", p1 + "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.01\n" + pi},
      {"1st: MKFP + PI", p1 + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.01\n" + pi},
      {"1st: none + PI", p1 + "[predictor]\nplugin = \"none\"\n[controller]\nplugin = \"pid\"\nkp = -1.0\nti = 14.2\n"},
      {"1st: MKFP + Eq. 32", p1 + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 0.01\n" + eq32},
      {"2nd: KFP + Eq. 31", p2 + "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 1.0\n" + eq31},
      {"2nd: SP + Eq. 31", p2 + "[predictor]\nplugin = \"smith\"\nalpha = 0.5\n" + eq31},
      {"2nd: MKFP + Eq. 32", p2 + "[predictor]\nplugin = \"mkfp\"\nrw_over_rv = 1.0\n" + eq32},
      {"1st: SP + PID, white ξ", p1 + "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = -1.0\n"
                                      "ti = 14.2\ntd = 1.0\n[[disturbance]]\nplugin = \"white\"\nvariance = 0.01\n"},
      // a sampled continuous plant with a fractional dead time, and coloured loads at its input
      {"FOPDT (θ = 7.5 Ts): KFP + PI, AR(1) load",
       "[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\n" + noise2 +
           "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.1\n[controller]\nplugin = \"pid\"\nkp = 0.5\nti = 10.0\n"
           "[[disturbance]]\nplugin = \"ar1\"\nphi = 0.95\nvariance = 0.05\n"},
      {"SOPDT (ζ = 0.5, θ = 2.5 Ts): SP + PI, ARMA(2,1) load",
       "[plant]\nplugin = \"sopdt\"\ngain = 1.0\nzeta = 0.5\nomega_n = 0.3\ntheta = 2.5\nts = 1.0\n" + noise1 +
           "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = 0.4\nti = 8.0\n"
           "[[disturbance]]\nplugin = \"arma\"\na = [-1.2, 0.5]\nc = [0.3]\nnoise_variance = 0.001\n"},
  };
}

using delaylab::test::monte_carlo;
}  // namespace

TEST_CASE("exact stationary variances agree with long Monte Carlo runs (2 × 10^5 samples)") {
  // 16 runs of 2 × 10^5 samples each, the first 10^3 left out: the windowed
  // estimator's mean removal and the transient bias it by well under its interval
  int compared = 0, covered = 0;
  for (const auto& loop : noisy_loops()) {
    const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 200000\nseed = 11\n" + loop.toml +
                                 "[metrics]\nstart = 1000\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    REQUIRE(x.linear());
    REQUIRE(x.stable);
    const auto mc = monte_carlo(e, 16);
    for (const auto& [metric, out] : std::vector<std::pair<std::string, int>>{
             {"var_e", ClosedLoop::e}, {"var_e_true", ClosedLoop::e_true}, {"var_u", ClosedLoop::u},
             {"var_du", ClosedLoop::du}, {"var_pred", ClosedLoop::pred}}) {
      const Aggregate& a = mc.at(metric);
      const double exact = x.variance[static_cast<std::size_t>(out)];
      INFO(loop.name << ": " << metric << " exact " << exact << ", Monte Carlo " << a.mean << " ± " << a.ci95);
      ++compared;
      covered += std::fabs(a.mean - exact) <= a.ci95;
      CHECK(std::fabs(a.mean - exact) <= 1.7 * a.ci95);  // 99.9%: every one
    }
  }
  INFO(covered << " of " << compared << " within their 95% interval");
  CHECK(covered >= compared * 85 / 100);  // about 95% of them, by chance
}

namespace {
bool stable_loop(const Experiment& e, int extra_delay = 0) {
  const Composition c = compose_closed_loop(e, extra_delay);
  REQUIRE(c.loop);
  const Eigen::MatrixXd a = c.loop->loop_matrix();
  return spectral_radius(a) < 1.0;
}

// The loop with the plant's gain times g and the design model as it was.
Experiment with_plant_gain(const std::string& toml, const Experiment& e, double g) {
  std::string b = "[", m = "[";
  for (std::size_t i = 0; i < e.design_model.b.size(); ++i) {
    b += (i ? ", " : "") + std::to_string(g * e.design_model.b[i]);
    m += (i ? ", " : "") + std::to_string(e.design_model.b[i]);
  }
  if (e.plant.entry->name != "arx") {  // a sampled continuous plant: its gain, the model as it was sampled
    char gain[64];
    std::snprintf(gain, sizeof gain, "plant.gain=%.17g", g * e.plant.params.number("gain"));
    return resolve(toml, {gain, "model.b=" + m + "]"});
  }
  return resolve(toml, {"plant.b=" + b + "]", "model.b=" + m + "]"});
}
}  // namespace

TEST_CASE("margins: the loop survives delay_margin_samples extra samples of delay and not one more, and the gain margin is where it goes unstable") {
  int with_delay_margin = 0, with_gain_margin = 0;
  for (const auto& loop : noisy_loops()) {
    const std::string toml = "[experiment]\nname = \"t\"\nsamples = 300\n" + loop.toml;
    const Experiment e = resolve(toml);
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    INFO(loop.name << ": GM " << x.margins.gain_margin << ", PM " << x.margins.phase_margin_deg << "°, DM "
                   << x.margins.delay_margin);
    REQUIRE(x.stable);
    REQUIRE(x.margins_note.empty());
    const Margins& m = x.margins;
    if (std::isfinite(m.delay_margin)) {
      ++with_delay_margin;
      const int k = static_cast<int>(m.delay_margin_samples);
      CHECK(stable_loop(e, k));
      CHECK_FALSE(stable_loop(e, k + 1));
      // |L| = 1 and ∠L = PM − 180° at the gain crossover, from (e^{jω} I − A)⁻¹ directly
      const OpenLoop ol = *compose_closed_loop(e).open;
      const std::complex<double> z = std::polar(1.0, m.gain_crossover);
      const Eigen::MatrixXcd zi = z * Eigen::MatrixXcd::Identity(ol.A.rows(), ol.A.cols()) - ol.A.cast<std::complex<double>>();
      const std::complex<double> L = -((ol.C.cast<std::complex<double>>() * zi.partialPivLu().solve(ol.B.cast<std::complex<double>>()))(0) + ol.D);
      CHECK(std::abs(L) == Approx(1.0).epsilon(1e-6));
      const double turn = std::remainder(std::arg(L) * 180.0 / std::numbers::pi - (m.phase_margin_deg - 180.0), 360.0);
      CHECK(turn == Approx(0.0).margin(1e-4));  // ∠L = PM − 180°, modulo a turn
    }
    if (std::isfinite(m.gain_margin)) {
      ++with_gain_margin;
      CHECK(stable_loop(with_plant_gain(toml, e, m.gain_margin * 0.999)));
      CHECK_FALSE(stable_loop(with_plant_gain(toml, e, m.gain_margin * 1.001)));
    }
  }
  CHECK(with_delay_margin >= 5);
  CHECK(with_gain_margin >= 5);
}

TEST_CASE("offsets after a unit set-point and load step agree with long noise-free runs (Eqs. 26, 30)") {
  const std::string plant = first_order_plant;
  const std::string pi = "[controller]\n" + pi_controller;
  struct Case {
    std::string name, predictor;
    bool load_offset;  // the KFP's G_F(1) ≠ 1 leaves one (Eq. 26), the MKFP's and SP's do not (Eq. 30)
  };
  for (const Case& c : {Case{"KFP", "plugin = \"kfp\"\nrw_over_rv = 0.01\n", true},
                        Case{"MKFP", "plugin = \"mkfp\"\nrw_over_rv = 0.01\n", false},
                        Case{"SP", "plugin = \"smith\"\n", false}}) {
    INFO(c.name);
    const std::string base = "[experiment]\nname = \"t\"\nsamples = 4000\n" + plant + "[predictor]\n" + c.predictor + pi;
    const Experiment sp = resolve(base + "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n");
    const Experiment load = resolve(base + "[[disturbance]]\nplugin = \"step\"\nat = 10\nsize = 1.0\n");
    const ExactAnalysis x = analyze_exactly(sp, ExactDepth::exact);
    const RunResult rs = run(sp), rl = run(load);
    REQUIRE(rs.status.ok());
    REQUIRE(rl.status.ok());
    const double e_sp = 1.0 - rs.trace.column("y").back(), e_load = -rl.trace.column("y").back();
    CHECK(x.offset_setpoint == Approx(e_sp).margin(1e-9));
    CHECK(x.offset_load == Approx(e_load).margin(1e-9));
    CHECK((std::fabs(x.offset_load) > 0.1) == c.load_offset);
  }
}

TEST_CASE("expected windowed metrics agree with the Monte Carlo means of the same estimators") {
  // short windows with transients in them: a set-point step and a load step inside the window
  int compared = 0, covered = 0;
  for (const auto& loop : noisy_loops()) {
    const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 300\nseed = 5\n" + loop.toml +
                                 "[setpoint]\nsteps = [{ at = 20, value = 1.0 }]\n"
                                 "[[disturbance]]\nplugin = \"step\"\nat = 150\nsize = 0.1\n[metrics]\nstart = 10\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
    REQUIRE(x.expected);
    const auto mc = monte_carlo(e, 2000);
    for (const char* metric : {"var_e", "var_e_true", "iae", "ise", "offset", "var_u", "var_du", "var_pred", "mean_pred"}) {
      const Aggregate& a = mc.at(metric);
      const double v = x.expected->at(metric);
      INFO(loop.name << ": " << metric << " expected " << v << ", Monte Carlo " << a.mean << " ± " << a.ci95);
      ++compared;
      covered += std::fabs(a.mean - v) <= a.ci95;
      CHECK(std::fabs(a.mean - v) <= 1.7 * a.ci95);
    }
  }
  INFO(covered << " of " << compared << " within their 95% interval");
  CHECK(covered >= compared * 85 / 100);
}

TEST_CASE("method = both: the replicates of a noise-free cell match their expected values to rounding") {
  // 40 identical runs: their mean differs from each by rounding, and so
  // their 95% interval is not 0 but ~1e-17: the check allows 1e-9 relative
  const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 300\nmethod = \"both\"\n" +
                               std::string(first_order_plant) + "[predictor]\nplugin = \"smith\"\n[controller]\n" +
                               pi_controller + setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n");
  const auto one = delaylab::test::one_cell_grid(e);
  std::vector<ResolvedCell>& cells = one->cells;
  analyze_cells(cells, 1);
  auto aggregates = aggregate(run_grid(cells, 40, RunnerOptions{}), 1);
  merge_exact(aggregates, cells);
  const nlohmann::json check = exact_check(aggregates, cells);
  INFO(check.dump(2));
  CHECK(check["compared"].get<int>() >= 8);
  CHECK(check["flagged"].get<int>() == 0);
  CHECK(check["outside_own_interval"].get<int>() == 0);
}

TEST_CASE("method = both: the check controls its family-wise error, whatever the dependence between cells") {
  // 225 cells sharing one noisy loop, their Monte Carlo means each 2.5
  // standard errors from the expected value: every one is outside its own
  // 95% interval (t975 for 7 degrees of freedom is 2.365), as correlated
  // cells (common random numbers) can all be at once. Holm's procedure at a
  // family-wise 5% flags none of them, and flags a mean 30 standard errors off.
  const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 300\nmethod = \"both\"\n" +
                               std::string(first_order_plant) +
                               "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n[predictor]\nplugin = \"smith\"\n"
                               "[controller]\n" + pi_controller + setpoint_step);
  const auto g = delaylab::test::one_cell_grid(e);
  std::vector<ResolvedCell>& one = g->cells;
  analyze_cells(one, 1);
  REQUIRE(one[0].exact->expected);
  REQUIRE(one[0].exact->noise_driven);
  const std::size_t count = 225, n = 8;
  std::vector<ResolvedCell> cells(count);
  std::vector<std::map<std::string, Aggregate>> aggregates(count);
  for (std::size_t c = 0; c < count; ++c) {
    cells[c].cell = &g->grid.cells[0];
    cells[c].experiment = std::make_unique<Experiment>(e);
    cells[c].exact = one[0].exact;
    for (const char* m : {"var_e", "var_u", "offset"}) {
      const double x = one[0].exact->expected->at(m), sd = 0.1 * std::max(1e-3, std::fabs(x));
      const double se = sd / std::sqrt(double(n));
      aggregates[c][m] = Aggregate{x + 2.5 * se, sd, student_t975(n - 1) * se, n};
    }
  }
  nlohmann::json check = exact_check(aggregates, cells);
  CHECK(check["compared"].get<int>() == 3 * 225);
  CHECK(check["outside_own_interval"].get<int>() == 3 * 225);
  CHECK(check["test"] == "holm");
  CHECK(check["flagged"].get<int>() == 0);
  CHECK(check["cells"].empty());
  // one mean 30 standard errors off is flagged, with its p-value, and nothing else
  Aggregate& off = aggregates[100]["var_e"];
  off.mean = one[0].exact->expected->at("var_e") + 30.0 * off.std / std::sqrt(double(n));
  check = exact_check(aggregates, cells);
  INFO(check.dump(1));
  CHECK(check["flagged"].get<int>() == 1);
  REQUIRE(check["cells"].size() == 1);
  CHECK(check["cells"][0]["cell"] == 100);
  CHECK(check["cells"][0]["metric"] == "var_e");
  CHECK(check["cells"][0]["p_value"].get<double>() < 0.05 / (3 * 225));
}

TEST_CASE("the Smith predictor on an integrating plant: not internally stable, its outputs bounded and analysed as they are seen") {
  // The SP's model integrates u with no feedback: a closed-loop pole at z = 1
  // that no output sees. A load step at the process input leaves the
  // classical offset K θ |load| (in samples: K d for a unit load).
  const std::string base =
      "[experiment]\nname = \"t\"\nsamples = 3000\n[plant]\nplugin = \"ipdt\"\ngain = 0.02\ntheta = 10.0\nts = 1.0\n"
      "disturbance_entry = \"input\"\n[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = 5.0\n"
      "ti = 40.0\n";
  const Experiment load = resolve(base + "[[disturbance]]\nplugin = \"step\"\nat = 50\nsize = -0.2\n");
  const ExactAnalysis x = analyze_exactly(load, ExactDepth::expected);
  REQUIRE(x.linear());
  CHECK_FALSE(x.stable);
  CHECK(x.spectral_radius == Approx(1.0).margin(1e-9));
  REQUIRE(x.outputs_bounded);
  REQUIRE(x.observed);
  CHECK(x.observed->loop_states < x.loop->loop_states);
  CHECK(x.observed_spectral_radius < 0.999);
  // every output of the reduced loop is the whole loop's, sample by sample
  const Eigen::MatrixXd whole = deterministic_response(*x.loop, load), seen = deterministic_response(*x.observed, load);
  REQUIRE(whole.rows() == seen.rows());
  for (const int o : {ClosedLoop::y, ClosedLoop::u, ClosedLoop::yhat, ClosedLoop::e, ClosedLoop::pred})
    CHECK((whole.col(o) - seen.col(o)).cwiseAbs().maxCoeff() < 1e-9);
  // and the simulation's: y settles 0.04 off, the offset the analysis gives per unit load
  const RunResult r = run(load);
  REQUIRE(r.status.ok());
  const double e_end = -r.trace.column("y").back();
  CHECK(e_end == Approx(-0.2 * x.offset_load).margin(1e-9));
  CHECK(x.offset_load == Approx(-0.02 * 10.0).margin(1e-9));
  CHECK_FALSE(x.margins_note.empty());  // margins describe a stable loop
  // its runs are averaged, not dropped as an unstable cell's are
  std::vector<ResolvedCell> cells(1);
  cells[0].experiment = std::make_unique<Experiment>(load);
  cells[0].exact = std::make_shared<const ExactAnalysis>(x);
  std::vector<std::map<std::string, Aggregate>> agg(1);
  agg[0]["iae"] = Aggregate{1.5, 0.0, 0.0, 2};
  merge_exact(agg, cells);
  CHECK(agg[0]["iae"].mean == 1.5);
}

TEST_CASE("a loop whose outputs see the unstable mode is not called bounded, however badly scaled") {
  for (const char* kp : {"-40.0", "1e10", "1e308"}) {  // 1e10 once blurred the rank to nothing: a crash
    INFO("kp = " << kp);
    const Experiment e = resolve(std::string("[experiment]\nname = \"t\"\nsamples = 500\n") + first_order_plant +
                                 "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = " + kp +
                                 "\nti = 14.2\n" + setpoint_step);
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::exact);
    CHECK_FALSE(x.stable);
    CHECK_FALSE(x.outputs_bounded);
    CHECK(std::isnan(x.variance[ClosedLoop::e]));
  }
}

namespace {
// Two passes in long double over z(t), t in [from, to): the windowed
// variance's reference, free of cancellation and of overflow.
long double two_pass_variance(const Eigen::MatrixXd& z, int output, long from, long to) {
  long double mean = 0;
  for (long t = from; t < to; ++t) mean += z(t, output);
  mean /= static_cast<long double>(to - from);
  long double ss = 0;
  for (long t = from; t < to; ++t) ss += (z(t, output) - mean) * (z(t, output) - mean);
  return ss / static_cast<long double>(to - from);
}
double relative_to(double value, long double ref) {
  return static_cast<double>(std::fabs((static_cast<long double>(value) - ref) / ref));
}
}  // namespace

TEST_CASE("expected and Monte Carlo windowed variances keep their digits on a 10^6-sample noise-free window") {
  // Issue 23 §4: a set-point and a load step leave a persistent mean in e and
  // u, and the one-pass Σm²/n − m̄² lost 7e-8 of the variance at 10^6
  // samples, on both sides of the `both` check alike. Each side against its
  // own long double two-pass reference: the exact side over the loop's
  // noise-free response, the Monte Carlo side over the run's trace.
  constexpr long samples = 1'000'000;
  const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = " + std::to_string(samples) + "\n" +
                               std::string(first_order_plant) + "[predictor]\nplugin = \"smith\"\n[controller]\n" +
                               pi_controller + setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n");
  const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
  REQUIRE(x.expected);
  REQUIRE(x.loop);
  const Eigen::MatrixXd z = deterministic_response(*x.loop, e);
  using Out = ClosedLoop::Output;
  const int d = e.design_model.delay;
  const long double ref_e = two_pass_variance(z, Out::e, 0, samples), ref_u = two_pass_variance(z, Out::u, 0, samples),
                    ref_du = two_pass_variance(z, Out::du, 1, samples),
                    ref_pred = two_pass_variance(z, Out::pred, d, samples);
  INFO("var_u " << x.expected->at("var_u") << " reference " << static_cast<double>(ref_u));
  CHECK(relative_to(x.expected->at("var_e"), ref_e) < 1e-11);
  CHECK(relative_to(x.expected->at("var_e_true"), ref_e) < 1e-11);
  CHECK(relative_to(x.expected->at("var_u"), ref_u) < 1e-11);
  CHECK(relative_to(x.expected->at("var_du"), ref_du) < 1e-11);
  CHECK(relative_to(x.expected->at("var_pred"), ref_pred) < 1e-11);

  const RunResult r = run(e);
  REQUIRE(r.status.ok());
  const Metrics m = compute_metrics(r.trace, metrics_window(e));
  Eigen::MatrixXd trace(samples, ClosedLoop::output_count);
  trace.setZero();
  for (long t = 0; t < samples; ++t) {
    const double y = r.trace.columns[Trace::c_y][std::size_t(t)], sp = r.trace.columns[Trace::c_y_sp][std::size_t(t)];
    const double u = r.trace.columns[Trace::c_u][std::size_t(t)];
    trace(t, Out::e) = y - sp;
    trace(t, Out::u) = u;
    trace(t, Out::du) = t > 0 ? u - r.trace.columns[Trace::c_u][std::size_t(t - 1)] : 0.0;
    if (t + d < samples) trace(t, Out::pred) = r.trace.columns[Trace::c_y][std::size_t(t + d)] - r.trace.columns[Trace::c_yhat][std::size_t(t)];
  }
  CHECK(relative_to(m.at("var_e"), two_pass_variance(trace, Out::e, 0, samples)) < 1e-11);
  CHECK(relative_to(m.at("var_u"), two_pass_variance(trace, Out::u, 0, samples)) < 1e-11);
  CHECK(relative_to(m.at("var_du"), two_pass_variance(trace, Out::du, 1, samples)) < 1e-11);
  CHECK(relative_to(m.at("var_pred"), two_pass_variance(trace, Out::pred, 0, samples - d)) < 1e-11);
}

TEST_CASE("expected metrics whose sums overflow are +inf, never 0 or NaN") {
  // Issue 24 §5: a white load of variance 1e306 made expected_var_e/u/du 0
  // (∞ − ∞ clamped at 0); with 1e308 the Monte Carlo ise was NaN.
  for (const char* variance : {"1e306", "1e308"}) {
    INFO("white load of variance " << variance);
    const Experiment e = resolve("[experiment]\nname = \"t\"\nsamples = 300\n" + std::string(first_order_plant) +
                                 "[predictor]\nplugin = \"smith\"\n[controller]\n" + pi_controller +
                                 "[[disturbance]]\nplugin = \"white\"\nvariance = " + variance + "\n");
    const ExactAnalysis x = analyze_exactly(e, ExactDepth::expected);
    REQUIRE(x.expected);
    for (const char* metric : {"var_e", "var_e_true", "ise", "var_u", "var_du", "var_pred"}) {
      const double v = x.expected->at(metric);
      INFO(metric << " = " << v);
      CHECK(v > 1e300);  // a finite value this large, or +inf; not 0, not NaN
    }
    CHECK(x.expected->at("iae") > 1e150);  // Σ E|e|: the square root of the scale
    const RunResult r = run(e);
    if (r.status.ok()) {
      const Metrics m = compute_metrics(r.trace, metrics_window(e));
      for (const char* metric : {"var_e", "var_e_true", "iae", "ise", "var_u", "var_du", "var_pred", "mean_pred", "offset"}) {
        INFO("Monte Carlo " << metric << " = " << m.at(metric));
        CHECK_FALSE(std::isnan(m.at(metric)));
      }
      CHECK(m.at("ise") > 1e300);
      CHECK(m.at("var_e") > 1e300);
    }
  }
}
