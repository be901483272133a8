#include "engine.hpp"

#include "atomic_file.hpp"
#include "csv.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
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

bool Trace::has_engine_layout() const noexcept {
  if (names.size() < c_fixed || columns.size() != names.size()) return false;
  for (std::size_t i = 0; i < c_fixed; ++i)
    if (names[i] != fixed_names[i]) return false;
  return true;
}

const std::vector<double>& Trace::column(const std::string& name) const {
  if (const auto* c = find(name)) return *c;
  throw Error("trace has no column '" + name + "'");
}

namespace {
std::atomic<std::uint64_t> next_engine_id{1};
}

Engine::Engine(const Experiment& experiment)
    : experiment_(experiment), setpoint_(experiment.setpoint_trajectory()), setpoint_scale_(1.0), id_(next_engine_id++) {
  for (double v : setpoint_) setpoint_scale_ = std::max(setpoint_scale_, std::fabs(v));
}

std::uint64_t run_key(const Experiment& experiment, std::uint64_t cell, std::uint64_t replicate) noexcept {
  if (experiment.common_random_numbers) return RandomStream::derive_key(experiment.seed, {replicate});
  return RandomStream::derive_key(experiment.seed, {cell, replicate});
}

namespace {
using enum Trace::Column;

// Samples of ξ asked of each disturbance at a time.
constexpr long xi_block = 256;

// The instance in `slot` restarted with `rng`, or a new one when there is
// none or it does not restart.
template <class Interface>
void restart_or_build(Instance<Interface>& slot, const PluginSpec& spec, const BuildContext& ctx) {
  if (slot.get() && slot->restart(ctx.rng)) return;
  slot = PluginRegistry::create<Interface>(*spec.entry, ctx);
}
}  // namespace

RunResult Engine::run(std::uint64_t key) const {
  Workspace ws;
  RunResult result;
  result.status = run_into(key, ws);
  result.trace = std::move(ws.trace_);
  return result;
}

RunStatus Engine::run_into(std::uint64_t key, Workspace& ws) const {
  const Experiment& e = experiment_;
  Trace& tr = ws.trace_;
  RunStatus st;
  const RandomStream stream(key);
  const long T = e.samples;
  const int d = e.design_model.delay;
  const std::size_t K = e.disturbances.size();
  long t = -1;
  // Which plugin is being called, for the message of a failed run:
  // 0 … K−1 disturbance k, then the others.
  enum Phase : long { building = -1, plant_measure = -2, predictor_update = -3, controller_compute = -4,
                      predictor_advance = -5, plant_advance = -6 };
  long phase = building;
  const PluginSpec* building_spec = nullptr;  // the plugin being built or restarted
  const bool same_engine = ws.engine_id == id_;
  ws.engine_id = 0;  // until this run ends well

  try {
    if (!same_engine) {  // another experiment's plugins, or a failed run's: build afresh
      ws.plant = {};
      ws.predictor = {};
      ws.controller = {};
      ws.disturbances.clear();
    }
    ws.disturbances.resize(K);
    building_spec = &e.plant;
    restart_or_build(ws.plant, e.plant, BuildContext{e.plant.params, nullptr, stream.substream(0), T});
    building_spec = &e.predictor;
    restart_or_build(ws.predictor, e.predictor,
                     BuildContext{e.predictor.params, &e.design_model, stream.substream(1), T});
    building_spec = &e.controller;
    restart_or_build(ws.controller, e.controller,
                     BuildContext{e.controller.params, &e.design_model, stream.substream(2), T});
    for (std::size_t k = 0; k < K; ++k) {
      building_spec = &e.disturbances[k];
      restart_or_build(ws.disturbances[k], e.disturbances[k],
                       BuildContext{e.disturbances[k].params, nullptr, stream.substream(3 + k), T});
    }
    building_spec = nullptr;
    Plant& plant = *ws.plant;
    Predictor& predictor = *ws.predictor;
    Controller& controller = *ws.controller;
    if (predictor.delay() != d)
      throw Error(who(e.predictor) + " was built for delay " + std::to_string(predictor.delay()) +
                  " but the design model has d = " + std::to_string(d));

    const std::size_t n_extra = predictor.extra_signals().size();
    if (!same_engine || tr.names.size() != c_fixed + n_extra) {
      tr.names.assign(Trace::fixed_names.begin(), Trace::fixed_names.end());
      for (const auto& name : predictor.extra_signals()) tr.names.push_back(name);
    }
    tr.columns.resize(tr.names.size());
    for (auto& c : tr.columns) c.resize(static_cast<std::size_t>(T));
    double* const col_t = tr.columns[c_t].data();
    double* const col_y = tr.columns[c_y].data();
    double* const col_y_true = tr.columns[c_y_true].data();
    double* const col_y_sp = tr.columns[c_y_sp].data();
    double* const col_u = tr.columns[c_u].data();
    double* const col_xi = tr.columns[c_xi].data();
    double* const col_yhat = tr.columns[c_yhat].data();
    ws.extra_columns.resize(n_extra);
    for (std::size_t k = 0; k < n_extra; ++k) ws.extra_columns[k] = tr.columns[c_fixed + k].data();
    double* const* const col_extra = ws.extra_columns.data();
    double* const col_extra0 = n_extra > 0 ? col_extra[0] : nullptr;
    ws.xi_parts.resize(K > 1 ? K * static_cast<std::size_t>(xi_block) : 0);
    const double* const setpoint = setpoint_.data();

    auto non_finite = [&](const std::string& signal, const std::string& plugin) {
      st.code = RunStatus::Code::non_finite;
      st.sample = t;
      st.signal = signal;
      st.plugin = plugin;
      st.message = "non-finite " + signal + " at sample " + std::to_string(t) + " from " + plugin;
    };
    // The predictor's extra signals feed nothing in the loop, so they are
    // recorded as they come and tested once a block is done, not every
    // sample: the first non-finite one before the sample `end` where the
    // block stopped ends the run there, as a test every sample would have.
    auto extras_non_finite = [&](long from, long end) {
      long first = end;  // the first bad sample of any extra signal
      std::size_t which = 0;
      for (std::size_t k = 0; k < n_extra; ++k)
        for (long s = from; s < first; ++s)
          if (!std::isfinite(col_extra[k][s])) {
            first = s, which = k;
            break;
          }
      if (first == end) return false;
      t = first;
      return non_finite(tr.names[c_fixed + which], who(e.predictor)), true;
    };
    // t and y*(t) depend on nothing in the loop: recorded for the samples
    // [t0, end) of a block once they have run, not one by one. They are the
    // same in every run of this experiment, so a workspace whose last run was
    // one of them, and ran to the end, holds them already (writing them, and
    // copying ξ to its column, took a grid 4% of its time).
    auto record_exogenous = [&](long t0, long end) {
      if (same_engine) return;
      for (long s = t0; s < end; ++s) col_t[s] = static_cast<double>(s);
      std::copy(setpoint + t0, setpoint + end, col_y_sp + t0);
    };

    // The divergence bound: given, or 10^6 × max(1, |y*|, |ξ|) over the samples so far.
    double scale = setpoint_scale_;
    const double given_bound = e.divergence_bound;
    // The first sample in [from, to) where |y| or |u| passes the bound, or
    // `to` when y(to) alone is known and passes it; −1 when none. y comes
    // before u within a sample.
    auto first_diverging = [&](long from, long to, bool y_at_to, double bound) -> long {
      for (long s = from; s < to; ++s)
        if (std::fabs(col_y[s]) > bound || std::fabs(col_u[s]) > bound) return s;
      return y_at_to && std::fabs(col_y[to]) > bound ? to : -1;
    };
    auto report_divergence = [&](long s, double bound) {
      t = s;
      const bool y_out = std::fabs(col_y[s]) > bound;
      st.code = RunStatus::Code::diverged;
      st.sample = s;
      st.signal = y_out ? "y" : "u";
      st.plugin = y_out ? who(e.plant) : who(e.controller);
      char text[160];
      std::snprintf(text, sizeof text, "diverged at sample %ld: |%s| = %.3g passed the divergence bound %.3g", s,
                    st.signal.c_str(), std::fabs(y_out ? col_y[s] : col_u[s]), bound);
      st.message = std::string(text) + " (" + st.plugin + "; [experiment] divergence_bound)";
    };
    // Ends the run if it diverged in [from, to) (and at `to` by y): unless an
    // extra signal went non-finite before, which is reported instead.
    auto diverged = [&](long from, long to, bool y_at_to, double bound) {
      const long s = first_diverging(from, to, y_at_to, bound);
      if (s < 0) return false;
      if (!extras_non_finite(from, s)) report_divergence(s, bound);
      return true;
    };

    bool stopped = false;
    for (long t0 = 0; t0 < T && !stopped; t0 += xi_block) {
      // ξ for samples t0 … t1−1, written to its column, where the loop reads
      // it: the one disturbance's block in place, or the sum of their blocks
      const long t1 = std::min(T, t0 + xi_block);
      const std::size_t len = static_cast<std::size_t>(t1 - t0);
      double* const xi = col_xi + t0;
      t = t0;
      if (K == 1) {
        phase = 0;
        ws.disturbances[0]->values(t0, std::span<double>(xi, len));
      } else {
        std::fill(xi, xi + len, 0.0);
        for (std::size_t k = 0; k < K; ++k) {
          phase = static_cast<long>(k);
          double* part = ws.xi_parts.data() + k * xi_block;
          ws.disturbances[k]->values(t0, std::span<double>(part, len));
          for (std::size_t i = 0; i < len; ++i) xi[i] += part[i];
        }
      }
      // The block runs up to its first non-finite ξ, which the plant never sees.
      long end = t0;
      while (end < t1 && !non_finite_value(xi[end - t0])) ++end;
      for (long s = t0; s < end; ++s) scale = std::max(scale, std::fabs(xi[s - t0]));
      const double bound = given_bound > 0.0 ? given_bound : 1e6 * scale;

      // Each value is recorded as soon as it exists, and tested before it is
      // handed on, from a register: nothing is kept across a plugin call but
      // u. The loop only notes which test failed; the message is built after.
      enum class Bad { none, y, y_true, yhat, u } bad = Bad::none;
      try {
        ControlInput in;
        // the sample counter in a register; t, in memory for the handlers, follows it
        for (long s = t0; s < end; ++s) {
          t = s;
          const std::size_t i = static_cast<std::size_t>(s);
          phase = plant_measure;
          const Measurement m = plant.measure(xi[s - t0]);
          col_y[i] = m.y;
          col_y_true[i] = m.y_true;
          if (non_finite_value(m.y) | non_finite_value(m.y_true)) {
            bad = non_finite_value(m.y) ? Bad::y : Bad::y_true;
            break;
          }
          in.t = s;
          in.y = m.y;
          in.setpoint = std::span<const double>(setpoint + i, static_cast<std::size_t>(d) + 2);
          phase = predictor_update;
          const Prediction& p = predictor.update(m.y);
          in.prediction = &p;
          const double yhat = p.yhat[static_cast<std::size_t>(d)];
          col_yhat[i] = yhat;
          if (non_finite_value(yhat)) {
            bad = Bad::yhat;
            break;
          }
          if (n_extra == 1)  // the common case (the Smith predictor's y_f): no loop
            col_extra0[i] = p.extra[0];
          else
            for (std::size_t k = 0; k < n_extra; ++k) col_extra[k][i] = p.extra[k];
          phase = controller_compute;
          const double u = controller.compute(in);
          col_u[i] = u;
          if (non_finite_value(u)) {
            bad = Bad::u;
            break;
          }
          phase = predictor_advance;
          predictor.advance(u);
          phase = plant_advance;
          plant.advance(col_u[i]);  // reloaded, not kept: no spill
        }
        if (bad == Bad::none) t = end;
      } catch (...) {  // a plugin threw at sample t: unless the loop diverged or an extra signal went bad before
        record_exogenous(t0, t);
        if (!diverged(t0, t, false, bound) && !extras_non_finite(t0, t)) throw;
        stopped = true;
        break;
      }
      record_exogenous(t0, t);
      // a loop that grew past the bound before (or as) it went non-finite diverged
      if (diverged(t0, t, bad == Bad::yhat || bad == Bad::u, bound)) {
        stopped = true;
        break;
      }
      switch (bad) {
        case Bad::none:
          if (end < t1) {  // t == end: the first non-finite ξ
            std::size_t k = 0;
            const std::size_t i = static_cast<std::size_t>(end - t0);
            while (k < K && std::isfinite(K == 1 ? xi[i] : ws.xi_parts[k * xi_block + i])) ++k;
            non_finite("xi", k < K ? who(e.disturbances[k]) : std::string("the sum of the disturbances"));
            stopped = true;
          }
          break;
        case Bad::y: non_finite("y", who(e.plant)), stopped = true; break;
        case Bad::y_true: non_finite("y_true", who(e.plant)), stopped = true; break;
        case Bad::yhat: non_finite("yhat", who(e.predictor)), stopped = true; break;
        case Bad::u:  // the extra signals of this sample come before u in the order of tests
          if (!extras_non_finite(t0, t + 1)) non_finite("u", who(e.controller));
          stopped = true;
          break;
      }
      if (extras_non_finite(t0, t)) stopped = true;
    }
    if (!stopped) t = T;
  } catch (...) {  // anything: the plugins' ABI is C++, and a throw of an int must fail the run alone
    std::string what = current_exception_text();
    const PluginSpec* spec = nullptr;
    const char* stage = "building the plugins";
    switch (phase) {
      case building:
        spec = building_spec;
        if (spec) stage = "building or restarting the plugins";
        break;
      case plant_measure: spec = &e.plant, stage = "measuring the plant"; break;
      case predictor_update: spec = &e.predictor, stage = "updating the predictor"; break;
      case controller_compute: spec = &e.controller, stage = "computing the control"; break;
      case predictor_advance: spec = &e.predictor, stage = "advancing the predictor"; break;
      case plant_advance: spec = &e.plant, stage = "advancing the plant"; break;
      default: spec = &e.disturbances[std::size_t(phase)], stage = "evaluating the disturbances"; break;
    }
    st.code = RunStatus::Code::failed;
    st.sample = t;
    if (spec) st.plugin = who(*spec);
    if (spec && what.starts_with(st.plugin + ": ")) what.erase(0, st.plugin.size() + 2);  // named once
    std::string at = t >= 0 ? "at sample " + std::to_string(t) + ", " : std::string();
    if (phase >= 0)
      at = "for samples " + std::to_string(t) + "…" + std::to_string(std::min(T, t + xi_block) - 1) + ", ";
    st.message = at + stage + (spec ? " (" + st.plugin + ")" : std::string()) + ": " + what;
  }
  tr.samples = std::max<long>(0, st.ok() ? T : t);
  for (auto& c : tr.columns) c.resize(static_cast<std::size_t>(tr.samples));
  if (st.ok()) ws.engine_id = id_;
  return st;
}

void write_trace_csv(const Trace& trace, const std::filesystem::path& file) {
  AtomicFile out(file);
  std::ostream& os = out.stream();
  os << csv_line(trace.names);  // the predictor names its extra signals: quoted if need be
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
