// The Kalman filter predictor shared by the kfp and mkfp plugins: the filter
// of <delaylab/kalman.hpp> on a given augmented state space, read out as
// ŷ(t+i|t) = x̂_{n+d−i}(t), i = 0 … d (docs/conventions.md, convention 4).
#pragma once

#include <delaylab/kalman.hpp>
#include <delaylab/plugin.hpp>

#include <variant>

namespace delaylab::plugins {

// The parameters both predictors declare.
inline std::vector<ParamDecl> kalman_predictor_parameters() {
  return {
      ParamDecl::number("rw_over_rv", 0.01).at_least(0.0).written("Rw/Rv").describe(
          "Rw/Rv, the tuning knob (convention 9): process over measurement noise covariance"),
      ParamDecl::number("rv", 1.0).above(0.0).written("Rv").describe("Rv; only the covariances scale with it, not the gains"),
      ParamDecl::string("mode", "steady-state", {"steady-state", "time-varying"}).written("filter mode")
          .describe("steady-state gain from the Riccati equation, or the time-varying filter of Eqs. 8-12"),
      ParamDecl::string("implementation", "structured", {"structured", "dense"}).written("implementation")
          .describe("exploit the shift structure of Φ, or plain matrix products (same numbers)"),
      ParamDecl::number_list("gamma1", std::vector<double>{}).written("Γ₁").describe("Γ1 (length n); empty: ones"),
      ParamDecl::number("initial_covariance", 1.0).written("M(0) scale").at_least(0.0).describe(
          "time-varying mode: M(0) = this × I"),
  };
}

// The base of both plugins: the filter on `ss`, its time update and its
// restart; a plugin adds do_update, reading the estimate with filter_update.
class KalmanPredictor : public Predictor {
 protected:
  KalmanPredictor(const BuildContext& ctx, StateSpace ss, std::vector<std::string> extra_signals = {},
                  std::vector<std::string> extra_labels = {})
      : Predictor(ctx.model->delay, std::move(extra_signals), std::move(extra_labels)),
        prediction_index_(prediction_indices(ss)),
        filter_(make(std::move(ss), ctx.params)) {}

  template <class F>
  decltype(auto) visit(F&& f) {
    return std::visit([&](auto& k) -> decltype(auto) { return f(k); }, filter_);
  }

  // Measurement update; writes ŷ(t+i|t) for i = 0 … d and returns x̂(t).
  const Eigen::VectorXd& filter_update(double y, std::span<double> yhat) {
    return visit([&](auto& k) -> const Eigen::VectorXd& {
      k.measurement_update(y);
      const Eigen::VectorXd& x = k.x_hat();
      const double* v = x.data();
      // the indices kept, not asked of the model each sample: four calls into the library a sample otherwise
      for (std::size_t i = 0; i < yhat.size(); ++i) yhat[i] = v[prediction_index_[i]];
      return x;
    });
  }
  void do_advance(double u) override {
    visit([&](auto& k) { k.time_update(u); });
  }
  // The steady-state filter is linear and time-invariant; its outputs are
  // ŷ(t+i|t) = x̂[prediction_index(i)], then the states `extra_states` reads
  // out as extra signals. The time-varying filter's gain L(t) changes with t.
  Linearity linearity_of(const std::vector<int>& extra_states) const {
    if (const auto* k = std::get_if<SteadyStateKalmanFilter>(&filter_)) {
      std::vector<int> out;
      for (int i = 0; i <= k->model().d; ++i) out.push_back(k->model().prediction_index(i));
      out.insert(out.end(), extra_states.begin(), extra_states.end());
      return Linearity::of(k->realization(out));
    }
    return Linearity::none(
        "mode = \"time-varying\": the Kalman gain L(t) of Eqs. 8-12 changes from sample to sample (not "
        "time-invariant); mode = \"steady-state\" is the linear time-invariant limit");
  }
  // The filter_update of every lane at once (<delaylab/lanes.hpp>), the states
  // `extra_states` read out as extra signals; null for the dense filter,
  // whose products are Eigen's.
  std::unique_ptr<PredictorLanes> lanes_of(std::vector<int> extra_states) const {
    if (std::visit([](const auto& k) { return k.implementation(); }, filter_) != Implementation::structured)
      return nullptr;
    return std::visit([&](const auto& k) -> std::unique_ptr<PredictorLanes> {
      return std::make_unique<Lanes>(KalmanFilterLanes(k), prediction_index_, std::move(extra_states));
    }, filter_);
  }
  // x̄ = x̂ = 0 and, time-varying, M = M(0): the filter as built.
  bool do_restart(const RandomStream&) override {
    visit([](auto& k) { k.reset(); });
    return true;
  }

 private:
  class Lanes final : public PredictorLanes {
   public:
    Lanes(KalmanFilterLanes filter, std::vector<Eigen::Index> prediction_index, std::vector<int> extra_states)
        : filter_(std::move(filter)), prediction_index_(std::move(prediction_index)), extra_states_(std::move(extra_states)) {}
    void restart(std::span<const RandomStream, lane_width>) override { filter_.reset(); }
    void update(const double* y, double* yhat, double* extra) override {
      filter_.measurement_update(LaneDouble::load(y));
      const LaneDouble* x = filter_.x_hat();
      for (std::size_t i = 0; i < prediction_index_.size(); ++i) x[prediction_index_[i]].store(yhat + i * lane_width);
      for (std::size_t j = 0; j < extra_states_.size(); ++j) x[extra_states_[j]].store(extra + j * lane_width);
    }
    void advance(const double* u) override { filter_.time_update(LaneDouble::load(u)); }

   private:
    KalmanFilterLanes filter_;
    std::vector<Eigen::Index> prediction_index_;
    std::vector<int> extra_states_;
  };

  // x̂'s index of ŷ(t+i|t), i = 0 … d (convention 4)
  static std::vector<Eigen::Index> prediction_indices(const StateSpace& ss) {
    std::vector<Eigen::Index> out;
    for (int i = 0; i <= ss.d; ++i) out.push_back(ss.prediction_index(i));
    return out;
  }
  std::vector<Eigen::Index> prediction_index_;
  using Filter = std::variant<KalmanFilter, SteadyStateKalmanFilter>;
  static Filter make(StateSpace ss, const Params& p) {
    const KalmanNoise noise{p.number("rw_over_rv") * p.number("rv"), p.number("rv")};
    const Implementation impl =
        p.string("implementation") == "dense" ? Implementation::dense : Implementation::structured;
    if (p.string("mode") == "time-varying") {
      const Eigen::MatrixXd m0 = p.number("initial_covariance") * Eigen::MatrixXd::Identity(ss.size(), ss.size());
      return Filter(std::in_place_type<KalmanFilter>, std::move(ss), noise, m0, impl);
    }
    try {
      return Filter(std::in_place_type<SteadyStateKalmanFilter>, std::move(ss), noise, impl);
    } catch (const RiccatiError& e) {
      throw ParamError("rw_over_rv", e.what());
    }
  }
  Filter filter_;
};

}  // namespace delaylab::plugins
