#include "analysis.hpp"

#include "closed_loop.hpp"
#include "exact.hpp"

#include <delaylab/innovation.hpp>
#include <delaylab/kalman.hpp>
#include <delaylab/predictor_filters.hpp>
#include <delaylab/spectrum.hpp>

#include <cmath>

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
    out["rv"] = p.number("rv");
    out["kalman_gain"] = std::vector<double>(sol.L.data(), sol.L.data() + sol.L.size());
    nlohmann::json ric = nlohmann::json::array();
    for (Eigen::Index r = 0; r < sol.M.rows(); ++r)
      for (Eigen::Index c = 0; c < sol.M.cols(); ++c) ric.push_back(sol.M(r, c));
    out["riccati"] = ric;
    out["riccati_size"] = sol.M.rows();
    out["filter_eigenvalues"] = complex_list(eigenvalues(sol.phi_bar));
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
  } else if (name == "imc") {  // the designed G_F, or the one given (plugins/predictors/imc)
    const std::vector<double>& num = p.numbers("filter_num");
    gf = num.empty() ? imc_filter(p.number("lambda"), static_cast<int>(p.integer("order")))
                     : rational_filter(num, p.numbers("filter_den"));
    if (num.empty()) {
      out["lambda"] = p.number("lambda");
      out["order"] = p.integer("order");
    }
    out["kalman_gain"] = nullptr;
    out["riccati"] = nullptr;
    out["filter_eigenvalues"] = complex_list(gf.poles);
    out["multiplications"] = nullptr;
  } else if (name == "filtered_smith") {  // G_F is the predictor filter F_r of horizon d
    out["lambda"] = p.number("lambda");
    const FilteredSmithDesign des = filtered_smith_design(m, p.number("lambda"), m.delay);  // d = 0: horizon 0
    gf = des.filter;
    out["cancelled_poles"] = complex_list(des.cancelled_poles);
    out["s"] = {{"num", des.u_num}, {"den", des.den}};
    out["kalman_gain"] = nullptr;
    out["riccati"] = nullptr;
    out["filter_eigenvalues"] = complex_list(gf.poles);
    out["multiplications"] = nullptr;
  } else {
    throw Error("analysis: predictor '" + name +
                "' declares no innovation form; the analysis covers smith, imc, filtered_smith, kfp and mkfp "
                "(Eqs. 14-15)");
  }
  out["filter_poles"] = complex_list(gf.poles);
  out["stable"] = gf.stable();
  out["gf"] = {{"num", gf.num}, {"den", gf.den}, {"dc_gain", gf.dc_gain()}};

  return out;
}

}  // namespace delaylab

namespace delaylab {

namespace {
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Whether the loop with k extra samples of plant delay is stable: the
// eigenvalues of the composed loop, independent of the frequency response.
bool stable_with_extra_delay(const Experiment& e, int k) {
  const Composition c = compose_closed_loop(e, k);
  const Eigen::MatrixXd a = c.loop->loop_matrix();
  return asymptotically_stable(a, eigenvalues(a));
}
}  // namespace

nlohmann::json closed_loop_json(const Experiment& e, const ExactAnalysis& a) {
  using Out = ClosedLoop::Output;
  nlohmann::json j;
  j["linear"] = a.linear();
  j["not_linear"] = a.not_linear;
  if (!a.linear()) return j;
  j["states"] = a.loop->loop_states;
  j["poles"] = complex_list(a.poles);
  j["spectral_radius"] = a.spectral_radius;
  j["stable"] = a.stable;
  if (a.outputs_bounded) {
    j["outputs_bounded"] = true;
    j["observed_states"] = a.observed->loop_states;
    j["observed_spectral_radius"] = a.observed_spectral_radius;
  }
  // the disturbances' own modes, apart from the loop's
  nlohmann::json exo = nlohmann::json::array();
  for (const auto& x : a.exogenous) {
    const char* side = x.side == ModeSide::inside ? "stable" : x.side == ModeSide::marginal ? "marginal" : "unstable";
    exo.push_back({{"origin", x.origin}, {"poles", complex_list(x.poles)},
                   {"radius", spectral_radius(x.poles)}, {"verdict", side}});
  }
  j["exogenous_modes"] = exo;
  j["stationary_variance"] = {{"e", finite_or_null(a.variance[Out::e])},
                              {"e_true", finite_or_null(a.variance[Out::e_true])},
                              {"u", finite_or_null(a.variance[Out::u])},
                              {"du", finite_or_null(a.variance[Out::du])},
                              {"pred", finite_or_null(a.variance[Out::pred])}};
  if (!a.not_stationary.empty()) j["not_stationary"] = a.not_stationary;
  j["offsets"] = {{"setpoint_step", finite_or_null(a.offset_setpoint)}, {"load_step", finite_or_null(a.offset_load)}};
  j["ise"] = {{"setpoint_step", finite_or_null(a.ise_setpoint)}, {"load_step", finite_or_null(a.ise_load)}};
  if (a.stable && a.margins_note.empty()) {
    const Margins& m = a.margins;
    nlohmann::json mj = {{"gain_margin", finite_or_null(m.gain_margin)},
                         {"gain_margin_db", finite_or_null(20.0 * std::log10(m.gain_margin))},
                         {"phase_crossover", finite_or_null(m.phase_crossover)},
                         {"phase_margin_deg", finite_or_null(m.phase_margin_deg)},
                         {"gain_crossover", finite_or_null(m.gain_crossover)},
                         {"delay_margin", finite_or_null(m.delay_margin)},
                         {"delay_margin_samples", finite_or_null(m.delay_margin_samples)},
                         {"gain_margin_lower", m.gain_margin_lower},
                         {"gain_margin_lower_db", finite_or_null(20.0 * std::log10(m.gain_margin_lower))},
                         {"gain_margin_lower_crossover", finite_or_null(m.gain_margin_lower_crossover)},
                         {"ms", finite_or_null(m.ms)},
                         {"ms_omega", finite_or_null(m.ms_omega)},
                         {"mt", finite_or_null(m.mt)},
                         {"mt_omega", finite_or_null(m.mt_omega)}};
    if (m.gain_margin_lower == 0.0) mj["gain_margin_lower_note"] = "none: no cut of the loop gain destabilises the loop";
    if (a.sample_time_s > 0.0) mj["delay_margin_s"] = finite_or_null(m.delay_margin * a.sample_time_s);
    if (!m.delay_margin_note.empty()) mj["delay_margin_note"] = m.delay_margin_note;
    // the whole-sample delay margin checked on the loop's eigenvalues
    if (std::isfinite(m.delay_margin_samples) && m.delay_margin_samples <= 200) {
      const int k = static_cast<int>(m.delay_margin_samples);
      mj["delay_margin_verified"] = stable_with_extra_delay(e, k) && !stable_with_extra_delay(e, k + 1);
    }
    j["margins"] = mj;
  } else {
    j["margins"] = nullptr;
    j["margins_note"] = a.margins_note;
  }
  if (a.expected) {
    nlohmann::json x = nlohmann::json::object();
    for (const auto& name : metric_names()) {
      const double v = a.expected->at(name);
      if (std::isfinite(v)) x[name] = v;
    }
    j["expected"] = x;
  }
  return j;
}

}  // namespace delaylab
