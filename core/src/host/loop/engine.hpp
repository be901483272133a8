// The loop engine: one run of an experiment.
//
// One run is T samples of a discrete-time SISO loop (docs/architecture.md, "The loop";
// docs/conventions.md, conventions 1 and 6). Exactly this, once per sample, in this order:
//
//   for t = 0 … T−1:
//     ξ(t)      = Σ_k disturbance_k(t)                        // exogenous
//     y(t), y_true(t) = plant.measure(ξ(t))                   // with and without measurement noise
//     p         = predictor.update(y(t))                      // ŷ(t+i|t), i = 0 … d
//     u(t)      = controller.compute({t, y(t), y*(t … t+d+1), p})
//     predictor.advance(u(t))                                 // time update
//     plant.advance(u(t))                                     // x(t+1)
//     record t, y, y_true, y_sp = y*(t), u, xi, yhat = ŷ(t+d|t), predictor extras
//
// ξ(t) is evaluated before the plant is measured because it enters the output
// without delay (y(t) = x_{n+d}(t) + D(t) + v(t), A D = c ξ). Disturbances
// depend on nothing in the loop, so each is asked for a block of 256 samples
// ahead (Disturbance::values); a disturbance that throws fails the run at the
// first sample of its block. Plugins never call each other. The engine owns
// all randomness: a run's key gives each plugin instance its own substream
// (slot 0 the plant, 1 the predictor, 2 the controller, 3 + k disturbance k).
// A non-finite value, or an exception from a plugin, ends the run with a
// status naming the sample, the signal and the plugin; it never ends the
// program. Values that feed the loop are tested before they are handed on
// (ξ for its whole block before the block runs, y and y_true before the
// predictor's update, ŷ before the controller, u before the advances), so no
// plugin is handed a non-finite input; at one sample the order of tests is
// ξ, y, y_true, ŷ, the extra signals, u. A run diverges when |y| or |u|
// passes the divergence bound ([experiment] divergence_bound, or
// 10^6 × max(1, |y*|, |ξ|) over the run so far): tested for each block once
// it has run (a loop that grows stays finite for long, and its metrics would
// overflow), it ends the run at the first such sample, like a non-finite value. The predictor's extra signals feed
// nothing and are tested once their block is recorded, which ends the run at
// the same sample. ξ is written to its column a block at a time, before the
// block runs; t and y_sp, the same in every run of an experiment, only when
// the workspace's last run was not one of them: the per-sample loop touches
// memory as little as it can, because memory accesses, not arithmetic, bound it.
//
// A grid runs this loop for four replicates at once where it can
// (run_lanes, lanes.cpp; docs/architecture.md, "Lanes"): the same steps in
// the same order, each plugin call serving four runs, for runs that end
// well; any other run is this one's, run_into.
#pragma once

#include "config.hpp"

#include <array>
#include <bit>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

// Not finite: the exponent's bits all ones. The engine tests every value
// this way, on its bits, with the constant in the instruction: std::isfinite
// loads two constants from memory per test, and memory accesses are what
// bound the loop.
inline bool non_finite_value(double x) noexcept { return (std::bit_cast<std::uint64_t>(x) << 1 >> 53) == 0x7ff; }

struct RunStatus {
  // not_run: a cell analysed exactly and not simulated (method = "exact")
  enum class Code { ok, non_finite, diverged, failed, not_run };
  Code code = Code::ok;
  long sample = -1;     // where it stopped (-1: before the loop)
  std::string signal;   // the non-finite or diverging signal
  std::string plugin;   // "predictor 'kfp'"
  std::string message;  // human-readable, complete
  bool ok() const noexcept { return code == Code::ok; }
  bool failed() const noexcept { return code != Code::ok && code != Code::not_run; }
};

// Column-major record of one run; columns[i] has `samples` values. The
// engine writes the columns in the order of Column, then the predictor's
// extra signals; code that reads its own traces (the metrics of every run of
// a grid) takes them by index, anything else by name.
struct Trace {
  enum Column : std::size_t { c_t, c_y, c_y_true, c_y_sp, c_u, c_xi, c_yhat, c_fixed };
  static constexpr auto fixed_names = loop_signal_names;
  static_assert(fixed_names.size() == c_fixed, "one name a Column");
  // Whether the first columns are those of Column.
  bool has_engine_layout() const noexcept;

  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  long samples = 0;  // rows actually recorded (less than T if the run stopped)

  const std::vector<double>& column(const std::string& name) const;
  const std::vector<double>* find(const std::string& name) const noexcept;
};

struct RunResult {
  RunStatus status;
  Trace trace;
};

class Engine;

// What one worker keeps from a run to the next: the trace's storage, and the
// plugin instances of the last engine it ran, which the next run of that
// engine restarts (PluginBase::restart) instead of building them again. A
// plugin that does not restart, or a run that fails, means building afresh.
// The trace is the engine's to write (its next run of the same experiment
// keeps the columns that do not change from run to run): others read it.
class Workspace {
 public:
  const Trace& trace() const noexcept { return trace_; }

 private:
  friend class Engine;
  Trace trace_;
  std::uint64_t engine_id = 0;  // whose instances these are; 0: none
  Instance<Plant> plant;
  Instance<Predictor> predictor;
  Instance<Controller> controller;
  std::vector<Instance<Disturbance>> disturbances;
  std::vector<double> xi_parts;  // one block of each disturbance's values, when there are several
  std::vector<double*> extra_columns;  // the trace's columns of the predictor's extra signals
};

struct LaneInstances;  // lanes.cpp

// What one worker keeps from a lanes run to the next (Engine::run_lanes):
// the four runs' columns, and the lane objects of the last engine it ran.
// The columns are lane-minor, sample t of lane k at t·lane_width + k, so a
// sample of the four runs is one vector store a signal, and their metrics
// are summed in one pass for the four (metrics.hpp); a run's own trace is
// made from them only when it is asked for (a plot, keep_runs).
class LaneWorkspace {
 public:
  LaneWorkspace();
  ~LaneWorkspace();
  LaneWorkspace(const LaneWorkspace&) = delete;
  LaneWorkspace& operator=(const LaneWorkspace&) = delete;

  // After a run_lanes that returned true, and while its engine lives: the
  // samples run; the four runs' column of signal c (Trace::Column, or
  // c_fixed + j for the predictor's extra signal j; not c_t nor c_y_sp),
  // lane-minor; y*(t), the same in every lane.
  long samples() const noexcept { return samples_; }
  const double* column(std::size_t c) const noexcept { return columns_[c].data(); }
  const double* setpoint() const noexcept { return setpoint_; }
  // Lane k's trace, bit for bit as run_into records it: made from the
  // columns the first time it is asked for after a run.
  const Trace& trace(std::size_t k) const;

 private:
  friend class Engine;
  std::vector<std::string> names_;            // the trace's columns
  std::vector<std::vector<double>> columns_;  // one a name; t and y* (the same in every lane) left empty
  long samples_ = 0;
  const double* setpoint_ = nullptr;
  mutable std::array<Trace, lane_width> traces_;
  mutable std::array<bool, lane_width> traced_{};  // traces_[k] is this run's
  std::uint64_t engine_id = 0;                     // whose lane objects these are; 0: none
  std::unique_ptr<LaneInstances> instances;
  std::vector<double*> extra_columns_;  // columns_ of the predictor's extra signals
  std::vector<double> buffers;  // one sample's ŷ and extra signals of every lane, one block of a disturbance's values
};

// The key of replicate `replicate` of grid cell `cell`: derived from
// (seed, cell, replicate), or (seed, replicate) with common random numbers.
// A cell analysed instead of simulated has a key too (cells.csv), and no Engine.
std::uint64_t run_key(const Experiment& experiment, std::uint64_t cell, std::uint64_t replicate) noexcept;

// Runs of one resolved experiment. Thread-safe: run() builds fresh instances.
class Engine {
 public:
  explicit Engine(const Experiment& experiment);

  std::uint64_t run_key(std::uint64_t cell, std::uint64_t replicate) const noexcept {
    return delaylab::run_key(experiment_, cell, replicate);
  }

  RunResult run(std::uint64_t key) const;
  // The same, recording into workspace.trace() and reusing what the workspace
  // kept from its last run (a grid worker keeps one per thread).
  RunStatus run_into(std::uint64_t key, Workspace& workspace) const;
  // lane_width runs at once (<delaylab/lanes.hpp>; docs/architecture.md,
  // "Lanes"), recorded into the workspace's columns, each run's bit for bit
  // what run_into records (workspace.trace(k)). Only for runs that end well: false when any lane meets a
  // non-finite value, a divergence or an exception, and the caller then runs
  // each key with run_into, which says what happened.
  bool run_lanes(std::span<const std::uint64_t, lane_width> keys, LaneWorkspace& workspace) const;

  const Experiment& experiment() const noexcept { return experiment_; }

 private:
  const Experiment& experiment_;
  std::vector<double> setpoint_;
  double setpoint_scale_;  // max(1, |y*|) over the horizon, for the derived divergence bound
  std::uint64_t id_;  // tells a workspace's plugins of this engine from another's
};

// Writes a trace as CSV: a header row, then one row per sample.
void write_trace_csv(const Trace& trace, const std::filesystem::path& file);

}  // namespace delaylab
