#include "analysis.hpp"

#include <delaylab/innovation.hpp>
#include <delaylab/kalman.hpp>

#include <Eigen/Eigenvalues>

namespace delaylab {

namespace {
nlohmann::json complex_list(const std::vector<std::complex<double>>& v) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& z : v) j.push_back({z.real(), z.imag()});
  return j;
}

}  // namespace

nlohmann::json analyze_predictor(const Experiment& e) {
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
    const std::vector<double>& g1 = p.numbers("gamma1");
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
    throw Error("analysis: predictor '" + name +
                "' declares no innovation form; the analysis covers smith, kfp and mkfp (Eqs. 14-15)");
  }
  out["filter_poles"] = complex_list(gf.poles);
  out["stable"] = gf.stable();
  out["gf"] = {{"num", gf.num}, {"den", gf.den}, {"dc_gain", gf.dc_gain()}};

  return out;
}

}  // namespace delaylab
