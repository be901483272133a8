#include "engine.hpp"

#include "atomic_file.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

namespace delaylab {

const std::vector<double>* Trace::find(const std::string& name) const noexcept {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &columns[i];
  return nullptr;
}

const std::vector<double>& Trace::column(const std::string& name) const {
  if (const auto* c = find(name)) return *c;
  throw Error("trace has no column '" + name + "'");
}

Engine::Engine(const Experiment& experiment) : experiment_(experiment), setpoint_(experiment.setpoint_trajectory()) {}

std::uint64_t Engine::run_key(std::uint64_t cell, std::uint64_t replicate) const noexcept {
  if (experiment_.common_random_numbers) return RandomStream::derive_key(experiment_.seed, {replicate});
  return RandomStream::derive_key(experiment_.seed, {cell, replicate});
}

namespace {
enum Column : std::size_t { c_t, c_y, c_y_true, c_y_sp, c_u, c_xi, c_yhat, c_fixed };

std::string who(const PluginSpec& s) { return std::string(to_string(s.entry->kind)) + " '" + s.entry->name + "'"; }
}  // namespace

RunResult Engine::run(std::uint64_t key) const {
  RunResult result;
  result.status = run_into(key, result.trace);
  return result;
}

RunStatus Engine::run_into(std::uint64_t key, Trace& tr) const {
  const Experiment& e = experiment_;
  RunStatus st;
  const RandomStream stream(key);
  const long T = e.samples;
  const int d = e.design_model.delay;
  long t = -1;
  const char* stage = "building the plugins";  // for the message of a failed run
  const PluginSpec* current = nullptr;         // the plugin being called, if one is

  try {
    auto plant = PluginRegistry::create<Plant>(
        *e.plant.entry, BuildContext{e.plant.params, nullptr, stream.substream(0), T});
    auto predictor = PluginRegistry::create<Predictor>(
        *e.predictor.entry, BuildContext{e.predictor.params, &e.design_model, stream.substream(1), T});
    auto controller = PluginRegistry::create<Controller>(
        *e.controller.entry, BuildContext{e.controller.params, &e.design_model, stream.substream(2), T});
    std::vector<Instance<Disturbance>> disturbances;
    for (std::size_t k = 0; k < e.disturbances.size(); ++k)
      disturbances.push_back(PluginRegistry::create<Disturbance>(
          *e.disturbances[k].entry, BuildContext{e.disturbances[k].params, nullptr, stream.substream(3 + k), T}));
    if (predictor->delay() != d)
      throw Error(who(e.predictor) + " was built for delay " + std::to_string(predictor->delay()) +
                  " but the design model has d = " + std::to_string(d));

    tr.names = {"t", "y", "y_true", "y_sp", "u", "xi", "yhat"};
    for (const auto& name : predictor->extra_signals()) tr.names.push_back(name);
    tr.columns.resize(tr.names.size());
    for (auto& c : tr.columns) c.resize(static_cast<std::size_t>(T));
    const std::size_t n_extra = predictor->extra_signals().size();
    std::vector<double*> col(tr.columns.size());  // c_fixed columns, then the extras
    for (std::size_t c = 0; c < col.size(); ++c) col[c] = tr.columns[c].data();

    const std::string plant_who = who(e.plant), pred_who = who(e.predictor), ctrl_who = who(e.controller);
    auto non_finite = [&](const std::string& signal, const std::string& plugin) {
      st.code = RunStatus::Code::non_finite;
      st.sample = t;
      st.signal = signal;
      st.plugin = plugin;
      st.message = "non-finite " + signal + " at sample " + std::to_string(t) + " from " + plugin;
    };

    // Which signal is non-finite, and from which plugin; false if none is
    // (a finite sum can overflow).
    std::vector<double> xi_parts(disturbances.size());
    auto find_non_finite = [&](double xi, double y, double y_true, const Prediction& p) {
      for (std::size_t k = 0; k < disturbances.size(); ++k)
        if (!std::isfinite(xi_parts[k])) return non_finite("xi", who(e.disturbances[k])), true;
      if (!std::isfinite(xi)) return non_finite("xi", "the sum of the disturbances"), true;
      if (!std::isfinite(y)) return non_finite("y", plant_who), true;
      if (!std::isfinite(y_true)) return non_finite("y_true", plant_who), true;
      if (!std::isfinite(p.yhat[static_cast<std::size_t>(d)])) return non_finite("yhat", pred_who), true;
      for (std::size_t k = 0; k < n_extra; ++k)
        if (!std::isfinite(p.extra[k])) return non_finite(tr.names[c_fixed + k], pred_who), true;
      return false;
    };

    for (t = 0; t < T; ++t) {
      const std::size_t i = static_cast<std::size_t>(t);
      stage = "evaluating the disturbances";
      double xi = 0.0;
      for (std::size_t k = 0; k < disturbances.size(); ++k) {
        current = &e.disturbances[k];
        xi += xi_parts[k] = disturbances[k]->value(t);
      }
      current = &e.plant;
      stage = "measuring the plant";
      const double y = plant->measure(xi);
      const double y_true = plant->true_output();
      stage = "updating the predictor";
      current = &e.predictor;
      const Prediction& p = predictor->update(y);
      const double yhat = p.yhat[static_cast<std::size_t>(d)];
      double extra_sum = 0.0;
      for (std::size_t k = 0; k < n_extra; ++k) extra_sum += p.extra[k];
      // one test on the sum per sample; only a non-finite sum looks closer
      if (!std::isfinite(xi + y + y_true + yhat + extra_sum)) {
        if (find_non_finite(xi, y, y_true, p)) break;
      }
      stage = "computing the control";
      current = &e.controller;
      const double u = controller->compute(
          ControlInput{t, y, std::span<const double>(setpoint_.data() + i, static_cast<std::size_t>(d) + 2), &p});
      if (!std::isfinite(u)) {
        non_finite("u", ctrl_who);
        break;
      }
      stage = "advancing the predictor";
      current = &e.predictor;
      predictor->advance(u);
      stage = "advancing the plant";
      current = &e.plant;
      plant->advance(u);

      col[c_t][i] = static_cast<double>(t);
      col[c_y][i] = y;
      col[c_y_true][i] = y_true;
      col[c_y_sp][i] = setpoint_[i];
      col[c_u][i] = u;
      col[c_xi][i] = xi;
      col[c_yhat][i] = yhat;
      for (std::size_t k = 0; k < n_extra; ++k) col[c_fixed + k][i] = p.extra[k];
    }
    if (t > T) t = T;
  } catch (const std::exception& ex) {
    st.code = RunStatus::Code::failed;
    st.sample = t;
    if (current) st.plugin = who(*current);
    st.message = (t >= 0 ? "at sample " + std::to_string(t) + ", " : std::string()) + std::string(stage) +
                 (current ? " (" + st.plugin + ")" : std::string()) + ": " + ex.what();
  }
  tr.samples = std::max<long>(0, st.ok() ? T : t);
  for (auto& c : tr.columns) c.resize(static_cast<std::size_t>(tr.samples));
  return st;
}

void write_trace_csv(const Trace& trace, const std::filesystem::path& file) {
  AtomicFile out(file);
  std::ostream& os = out.stream();
  for (std::size_t c = 0; c < trace.names.size(); ++c) os << (c ? "," : "") << trace.names[c];
  os << '\n';
  os << std::setprecision(10);
  for (long r = 0; r < trace.samples; ++r) {
    for (std::size_t c = 0; c < trace.columns.size(); ++c) {
      if (c) os << ',';
      if (c == 0)
        os << static_cast<long>(trace.columns[c][static_cast<std::size_t>(r)]);
      else
        os << trace.columns[c][static_cast<std::size_t>(r)];
    }
    os << '\n';
  }
  out.commit();
}

}  // namespace delaylab
