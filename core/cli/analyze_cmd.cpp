// `delaylab analyze`: the innovation-model analysis of the experiment's
// predictor at steady state (Eqs. 14-15): ŷ(t+d|t) = G_p u(t) + G_F [y(t) − G_m u(t)].
//
// kfp, mkfp: the Riccati solution and gain for the predictor's Rw/Rv on the
// design model (Eqs. 6-7, or 28 for mkfp; a time-varying filter converges to
// this), G_F = e_kᵀ(I − Φ̄q⁻¹)⁻¹L, the eigenvalues of Φ̄ = Φ − LΘΦ, and the
// multiplications per sample of the dense and structured implementations
// (counted by running the filter on a counting scalar). smith: G_F is the
// exponential filter α/(1 − (1−α)q⁻¹). Other predictors have no declared
// innovation form.
//
// JSON: {predictor, model: {a, b, delay}, rw_over_rv, kalman_gain (state
// order of Eqs. 6-7 or 28, x_p first), riccati (row-major), filter_poles
// ([re, im] of G_F's poles), filter_eigenvalues (of Φ̄), stable, gf: {num, den
// (powers of q⁻¹, den[0] = 1), dc_gain}, multiplications: {dense, structured}
// for the predictor's mode, multiplications_all: {mode: {implementation:
// {multiplications, divisions, additions}}}}.
#include "common.hpp"

#include <delaylab/innovation.hpp>
#include <delaylab/kalman.hpp>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace delaylab::cli {

namespace {

nlohmann::json complex_list(const std::vector<std::complex<double>>& v) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& z : v) j.push_back({z.real(), z.imag()});
  return j;
}

std::string poly(const std::vector<double>& c) {
  std::string s;
  char b[48];
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i == 0)
      std::snprintf(b, sizeof b, "%.6g", c[i]);
    else
      std::snprintf(b, sizeof b, " %c %.6g q^-%zu", c[i] < 0 ? '-' : '+', std::fabs(c[i]), i);
    s += b;
  }
  return s;
}

}  // namespace

int command_analyze(const RunOptions& opt, bool json, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const Experiment e = load_document(opt).resolve(reg);
  const std::string name = e.predictor.entry->name;
  const Params& p = e.predictor.params;
  const ArxModel& m = e.design_model;

  nlohmann::json out;
  out["predictor"] = name;
  out["model"] = {{"a", m.a}, {"b", m.b}, {"delay", m.delay}};
  FilterTransferFunction gf;
  if (name == "smith") {
    gf = exponential_filter(p.number("alpha"));
    out["alpha"] = p.number("alpha");
    out["kalman_gain"] = nullptr;
    out["riccati"] = nullptr;
    out["filter_eigenvalues"] = complex_list(gf.poles);
    out["multiplications"] = nullptr;
  } else if (name == "kfp" || name == "mkfp") {
    const auto& g = p.numbers("gamma1");
    const Eigen::VectorXd g1 = Eigen::Map<const Eigen::VectorXd>(g.data(), static_cast<Eigen::Index>(g.size()));
    const StateSpace ss = name == "kfp" ? augmented_state_space(m, g1) : disturbance_augmented_state_space(m, g1);
    const KalmanNoise noise{p.number("rw_over_rv") * p.number("rv"), p.number("rv")};
    const SteadyStateSolution sol = solve_filter_riccati(ss, noise);
    gf = innovation_filter(ss, sol.L);
    out["rw_over_rv"] = p.number("rw_over_rv");
    out["kalman_gain"] = std::vector<double>(sol.L.data(), sol.L.data() + sol.L.size());
    nlohmann::json ric = nlohmann::json::array();
    for (Eigen::Index r = 0; r < sol.M.rows(); ++r)
      for (Eigen::Index c = 0; c < sol.M.cols(); ++c) ric.push_back(sol.M(r, c));
    out["riccati"] = ric;
    out["riccati_size"] = sol.M.rows();
    const Eigen::EigenSolver<Eigen::MatrixXd> es(sol.phi_bar);
    std::vector<std::complex<double>> eig(es.eigenvalues().data(), es.eigenvalues().data() + es.eigenvalues().size());
    out["filter_eigenvalues"] = complex_list(eig);
    nlohmann::json all;
    for (KalmanMode mode : {KalmanMode::time_varying, KalmanMode::steady_state})
      for (Implementation impl : {Implementation::dense, Implementation::structured}) {
        const MultiplicationCount c = count_multiplications(ss, impl, mode);
        all[mode == KalmanMode::time_varying ? "time-varying" : "steady-state"]
           [impl == Implementation::dense ? "dense" : "structured"] = {
               {"multiplications", c.multiplications}, {"divisions", c.divisions}, {"additions", c.additions}};
      }
    const std::string mode = p.string("mode");
    out["mode"] = mode;
    out["multiplications"] = {{"dense", all[mode]["dense"]["multiplications"]},
                              {"structured", all[mode]["structured"]["multiplications"]}};
    out["multiplications_all"] = all;
  } else {
    throw Error("analyze: predictor '" + name +
                "' declares no innovation form; the analysis covers smith, kfp and mkfp (Eqs. 14-15)");
  }
  out["filter_poles"] = complex_list(gf.poles);
  out["stable"] = gf.stable();
  out["gf"] = {{"num", gf.num}, {"den", gf.den}, {"dc_gain", gf.dc_gain()}};

  if (json) {
    std::cout << out.dump(2) << '\n';
    return exit_ok;
  }
  auto row = [](const std::string& k, const std::string& v) { std::printf("  %-22s %s\n", k.c_str(), v.c_str()); };
  std::printf("%s: innovation model of predictor '%s' (Eqs. 14-15)\n", e.name.c_str(), name.c_str());
  row("design model", "A = " + poly([&] { std::vector<double> a{1.0}; a.insert(a.end(), m.a.begin(), m.a.end()); return a; }()) +
                          ", B' = " + poly(m.b) + ", d = " + std::to_string(m.delay));
  row("G_p", "q^-1 B'/A");
  row("G_m", "q^-" + std::to_string(1 + m.delay) + " B'/A");
  row("G_F numerator", poly(gf.num));
  row("G_F denominator", poly(gf.den));
  char b[96];
  std::snprintf(b, sizeof b, "%.9g%s", gf.dc_gain(), std::fabs(gf.dc_gain() - 1) < 1e-9 ? "  (= 1: offset-free, Eq. 30)" : "  (≠ 1: biased for steps, Eq. 26)");
  row("G_F(1)", b);
  std::string poles;
  for (const auto& z : gf.poles) {
    std::snprintf(b, sizeof b, "%s%.5g%+.5gj (|%.4g|)", poles.empty() ? "" : ", ", z.real(), z.imag(), std::abs(z));
    poles += b;
  }
  row("G_F poles", poles.empty() ? "none" : poles);
  row("stable", gf.stable() ? "yes (all poles inside the unit circle)" : "NO");
  if (out["kalman_gain"].is_array()) {
    std::string l;
    for (double v : out["kalman_gain"]) {
      std::snprintf(b, sizeof b, "%s%.6g", l.empty() ? "" : ", ", v);
      l += b;
    }
    row("Kalman gain L", "[" + l + "]" + (name == "mkfp" ? "  (x_p first)" : ""));
    std::string ev;
    for (const auto& z : out["filter_eigenvalues"]) {
      std::snprintf(b, sizeof b, "%s%.4g%+.4gj", ev.empty() ? "" : ", ", z[0].get<double>(), z[1].get<double>());
      ev += b;
    }
    row("filter eigenvalues", ev + "  (of Φ − LΘΦ)");
    const auto& all = out["multiplications_all"];
    std::snprintf(b, sizeof b, "dense %ld, structured %ld (time-varying); dense %ld, structured %ld (steady-state)",
                  all["time-varying"]["dense"]["multiplications"].get<long>(),
                  all["time-varying"]["structured"]["multiplications"].get<long>(),
                  all["steady-state"]["dense"]["multiplications"].get<long>(),
                  all["steady-state"]["structured"]["multiplications"].get<long>());
    row("multiplications/step", b);
  }
  return exit_ok;
}

}  // namespace delaylab::cli
