#include "scalar_lanes.hpp"

#include <array>
#include <span>
#include <type_traits>
#include <vector>

namespace delaylab {

namespace {
constexpr std::size_t W = lane_width;

// lane_width scalar instances of a plugin, restarted (or built) with each lane's stream.
template <class Interface>
struct ScalarLanes {
  std::array<Instance<Interface>, W> instances;
  const PluginSpec* spec = nullptr;
  const ArxModel* model = nullptr;
  long samples = 0;
  void restart_all(std::span<const RandomStream, W> streams) {
    for (std::size_t k = 0; k < W; ++k) {
      Instance<Interface>& slot = instances[k];
      if (slot.get() && slot->restart(streams[k])) continue;
      slot = PluginRegistry::create<Interface>(*spec->entry, BuildContext{spec->params, model, streams[k], samples});
    }
  }
};

class ScalarPlantLanes final : public PlantLanes, public ScalarLanes<Plant> {
 public:
  void restart(std::span<const RandomStream, W> streams) override { restart_all(streams); }
  void measure(const double* xi, double* y, double* y_true) override {
    for (std::size_t k = 0; k < W; ++k) {
      const Measurement m = instances[k]->measure(xi[k]);
      y[k] = m.y, y_true[k] = m.y_true;
    }
  }
  void advance(const double* u) override {
    for (std::size_t k = 0; k < W; ++k) instances[k]->advance(u[k]);
  }
};

class ScalarPredictorLanes final : public PredictorLanes, public ScalarLanes<Predictor> {
 public:
  void restart(std::span<const RandomStream, W> streams) override { restart_all(streams); }
  void update(const double* y, double* yhat, double* extra) override {
    for (std::size_t k = 0; k < W; ++k) {
      const Prediction& p = instances[k]->update(y[k]);
      for (std::size_t i = 0; i < p.yhat.size(); ++i) yhat[i * W + k] = p.yhat[i];
      for (std::size_t j = 0; j < p.extra.size(); ++j) extra[j * W + k] = p.extra[j];
    }
  }
  void advance(const double* u) override {
    for (std::size_t k = 0; k < W; ++k) instances[k]->advance(u[k]);
  }
};

class ScalarControllerLanes final : public ControllerLanes, public ScalarLanes<Controller> {
 public:
  std::size_t predictions = 0, extras = 0;  // d + 1 and E
  void restart(std::span<const RandomStream, W> streams) override { restart_all(streams); }
  void compute(long t, const double* y, std::span<const double> setpoint, const double* yhat, const double* extra,
               double* u) override {
    lane_values_.resize(W * (predictions + extras));
    for (std::size_t k = 0; k < W; ++k) {  // lane k's ŷ and extra signals, as its own Prediction
      double* mine = lane_values_.data() + k * (predictions + extras);
      for (std::size_t i = 0; i < predictions; ++i) mine[i] = yhat[i * W + k];
      for (std::size_t j = 0; j < extras; ++j) mine[predictions + j] = extra[j * W + k];
      const Prediction p{std::span<const double>(mine, predictions), std::span<const double>(mine + predictions, extras)};
      u[k] = instances[k]->compute(ControlInput{t, y[k], setpoint, &p});
    }
  }

 private:
  std::vector<double> lane_values_;
};

class ScalarDisturbanceLanes final : public DisturbanceLanes, public ScalarLanes<Disturbance> {
 public:
  void restart(std::span<const RandomStream, W> streams) override { restart_all(streams); }
  void values(long t0, std::span<double> out) override {
    const std::size_t len = out.size() / W;
    lane_values_.resize(len);
    for (std::size_t k = 0; k < W; ++k) {
      instances[k]->values(t0, lane_values_);
      for (std::size_t i = 0; i < len; ++i) out[i * W + k] = lane_values_[i];
    }
  }

 private:
  std::vector<double> lane_values_;
};

}  // namespace

template <class Interface>
std::unique_ptr<LanesOf<Interface>> scalar_lanes(const PluginSpec& spec, const ArxModel* model, long samples,
                                                 std::size_t predictions, std::size_t extras) {
  const auto made = [&]<class Adapter>(std::unique_ptr<Adapter> lanes) {
    lanes->spec = &spec;
    lanes->model = model;
    lanes->samples = samples;
    return lanes;
  };
  if constexpr (std::is_same_v<Interface, Plant>) return made(std::make_unique<ScalarPlantLanes>());
  if constexpr (std::is_same_v<Interface, Predictor>) return made(std::make_unique<ScalarPredictorLanes>());
  if constexpr (std::is_same_v<Interface, Disturbance>) return made(std::make_unique<ScalarDisturbanceLanes>());
  if constexpr (std::is_same_v<Interface, Controller>) {
    auto lanes = made(std::make_unique<ScalarControllerLanes>());
    lanes->predictions = predictions;
    lanes->extras = extras;
    return lanes;
  }
}

template std::unique_ptr<PlantLanes> scalar_lanes<Plant>(const PluginSpec&, const ArxModel*, long, std::size_t,
                                                         std::size_t);
template std::unique_ptr<PredictorLanes> scalar_lanes<Predictor>(const PluginSpec&, const ArxModel*, long,
                                                                 std::size_t, std::size_t);
template std::unique_ptr<ControllerLanes> scalar_lanes<Controller>(const PluginSpec&, const ArxModel*, long,
                                                                   std::size_t, std::size_t);
template std::unique_ptr<DisturbanceLanes> scalar_lanes<Disturbance>(const PluginSpec&, const ArxModel*, long,
                                                                     std::size_t, std::size_t);

}  // namespace delaylab
