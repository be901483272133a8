// Experiment files (TOML): parsing, --set overrides, validation, resolution.
//
// Sections (docs/experiment-file.md): [experiment], [plant],
// [model], [predictor], [controller], [setpoint], [[disturbance]], [metrics].
// A plugin section's keys are `plugin` and the parameters its plugin
// declares. Everything is validated before anything runs; each error names
// `file:line:column` (or the --set that caused it), the parameter path and
// what would be valid, with "did you mean" for near misses.
#pragma once

#include "loader.hpp"

#include <delaylab/model.hpp>
#include <delaylab/params.hpp>

#include <nlohmann/json_fwd.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

// Where a value came from: "file:line:column", or "--set path=value".
struct SourceLocation {
  std::string text;
  std::string str() const { return text; }
};

struct PluginSpec {
  std::string section;  // "plant", "predictor", "disturbance[0]", ...
  const PluginEntry* entry = nullptr;
  Params params;
  SourceLocation at;                              // the section
  std::map<std::string, SourceLocation> key_at;   // each given key
  // What the instance built to check the parameters said of its linearity
  // (kept, so that the exact analysis builds nothing again), and a
  // predictor's extra signals.
  std::shared_ptr<const Linearity> linearity;
  std::vector<std::string> extra_signals, extra_labels;  // extra_labels: as plots write them (labels.hpp)
  const SourceLocation& where(const std::string& key) const;
};

// "predictor 'kfp'": the plugin as messages name it.
std::string who(const PluginSpec& spec);

// The signals every run records first, in this order (the engine's trace
// columns, loop/engine.hpp: Trace::Column); a predictor's own follow them.
inline constexpr std::array<std::string_view, 7> loop_signal_names = {"t", "y", "y_true", "y_sp", "u", "xi", "yhat"};

struct SetpointStep {
  long at = 0;
  double value = 0.0;
};

struct MetricsSpec {
  long start = 0;           // first sample of the metrics window
  long end = -1;            // one past the last; -1 = the horizon
  long offset_samples = 50; // N: `offset` is the mean of y* − y over the window's last N samples
};

struct Experiment {
  std::string name;
  std::filesystem::path file;  // empty for an in-memory document
  long samples = 0;
  std::uint64_t seed = 1;
  long replicates = 1;
  std::string description;
  bool common_random_numbers = false;  // run keys from (seed, replicate) only
  enum class Method { monte_carlo, exact, both };
  Method method = Method::monte_carlo;  // how cells are evaluated (exact.hpp)
  double divergence_bound = 0.0;        // |y|, |u| beyond it: diverged (0: derived, engine.hpp)
  std::optional<bool> keep_runs;        // every run's record, or aggregates only; unset: by size (keep_runs())
  std::string figure, caption;         // for the paper's suite
  PluginSpec plant, predictor, controller;
  std::vector<PluginSpec> disturbances;
  ArxModel design_model;  // the model predictor and controller see
  double sample_time_s = 0.0;  // Ts, when the plant gives one (a sampled continuous model); 0: samples only
  double setpoint_initial = 0.0;
  std::vector<SetpointStep> setpoint_steps;
  MetricsSpec metrics;
  std::vector<std::string> signals;  // the columns of a run's trace: the engine's, then the predictor's own

  // y*(t) for t = 0 … samples + d + 1 (the controller reads d + 2 ahead).
  std::vector<double> setpoint_trajectory() const;
  // The resolved experiment, every parameter with its value (defaults too).
  nlohmann::json to_json() const;
};

// A parsed experiment file plus overrides, not yet resolved against plugins.
class ExperimentDocument {
 public:
  static ExperimentDocument parse_file(const std::filesystem::path& file);
  static ExperimentDocument parse_string(const std::string& text, const std::string& name);
  // The text of the file `file` (read before: a result store keeps it), as parse_file() would parse it.
  static ExperimentDocument parse_text(const std::string& text, const std::filesystem::path& file);
  ExperimentDocument(const ExperimentDocument&);
  ExperimentDocument& operator=(const ExperimentDocument&);
  ExperimentDocument(ExperimentDocument&&) noexcept;
  ExperimentDocument& operator=(ExperimentDocument&&) noexcept;
  ~ExperimentDocument();

  // "--set path=value": value is TOML (0.5, true, [1, 2], "text"); a bare
  // word is a string. Paths: section.key, disturbance[i].key, an entry of a
  // choice axis by index or label (grid.predictor[KFP].alpha), and a quoted
  // key that holds dots (grid."model.gain_factor"). An inline table replaces
  // a whole section (or sets a grid axis), keys the file gave it included:
  // predictor={plugin = "kfp", rw_over_rv = 0.01}, disturbance[0]={…}. A path
  // in a section that a choice axis replaces in every cell is refused.
  void set(const std::string& assignment);
  // Sets one value at `path`; `origin` names where it came from in errors.
  void set_value(const std::string& path, const ParamValue& value, const std::string& origin);

  // Applies the [reduced] table (path = value overrides: fewer samples and
  // replicates for CI), as if each were a --set.
  void apply_reduced();

  // Validates everything (types, ranges, unknown keys, plugin names, and each
  // plugin's own checks by building one instance) and resolves defaults.
  Experiment resolve(const PluginRegistry& registry) const;
  // A section that a plugin-choice axis replaces in every cell ([predictor]
  // beside [[grid.predictor]]) is never resolved: its plugin and the names of
  // its keys are checked all the same, so that no key is silently ignored.
  void check_replaced_sections(const PluginRegistry& registry) const;

  const std::filesystem::path& file() const noexcept;
  std::string source_text() const;  // the file as written (for reports)
  // The integer at `path` ("experiment.replicates") as written, before any
  // validation (for sizes that must be checked before resolve() allocates),
  // a whole number (3.0) as resolve() reads it; nullopt when there is none.
  std::optional<std::int64_t> integer_at(const std::string& path) const;

 struct Impl;  // defined in document.hpp

 private:
  explicit ExperimentDocument(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  friend struct Grid expand_grid(const ExperimentDocument&);
  friend class GridCell;
  friend std::optional<std::size_t> count_cells(const ExperimentDocument&);
  friend std::vector<struct Expectation> parse_expectations(const ExperimentDocument&, const struct Grid&);
  friend std::vector<struct PlotSpec> parse_plots(const ExperimentDocument&);
  friend struct TuneAccess;  // tune/tune.cpp: reads [tune], writes tuned.toml
};

// The sections whose keys are declared like a plugin's parameters
// ([experiment], [model], [metrics]), for validation and for the
// experiment-file reference (`delaylab describe --docs sections`).
struct SectionDecl {
  std::string name, doc;
  std::vector<ParamDecl> keys;
  std::string heading;  // the reference's heading when not "[name]" (`[model] from = "…"`)
  // (key in seconds, key in samples) for the keys that may be given in
  // seconds when the plant has a sample time (host_time_keys, seconds.hpp)
  std::vector<std::pair<std::string, std::string>> seconds_keys;
};
std::vector<SectionDecl> section_declarations();

// A parameter's value as JSON of its own type (1.5, 3, true, "text", [1, 2]);
// a non-finite number, which JSON cannot hold, as TOML writes it ("-inf").
nlohmann::json param_value_json(const ParamValue& value);

// Levenshtein-nearest candidate within a small distance, or empty.
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace delaylab
