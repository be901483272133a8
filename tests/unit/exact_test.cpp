// The exact analysis (exact.hpp) against independent references: SLICOT's
// SB03MD for the Lyapunov equation, long Monte Carlo runs for the stationary
// variances and for the expected windowed metrics, long noise-free runs for
// the offsets, and the composed loop's eigenvalues with extra plant delay or
// gain for the margins.
#include "test_support.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"
#include "lyapunov.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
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
      const double rho = Eigen::EigenSolver<Eigen::MatrixXd>(a, false).eigenvalues().cwiseAbs().maxCoeff();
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
  };
}

// Monte Carlo means and 95% half-widths of the metrics over `replicates` runs.
std::map<std::string, Aggregate> monte_carlo(const Experiment& e, long replicates) {
  Grid grid;
  grid.cells.push_back(GridCell{0, nlohmann::json::object(), ExperimentDocument::parse_string("", "unused")});
  std::vector<ResolvedCell> cells(1);
  cells[0].cell = &grid.cells[0];
  cells[0].experiment = std::make_unique<Experiment>(e);
  cells[0].engine = std::make_unique<Engine>(*cells[0].experiment);
  const GridResult result = run_grid(cells, replicates, RunnerOptions{});
  return aggregate(result, 1)[0];
}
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
