// The subcommands of the delaylab CLI, one function each.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace delaylab::cli {

inline constexpr int exit_ok = 0;
inline constexpr int exit_run_failed = 1;
inline constexpr int exit_bad_input = 2;
inline constexpr int exit_expectation_failed = 3;
inline constexpr int exit_infeasible = 4;  // tune: no setting of a cell meets its constraints

struct CommonOptions {
  std::vector<std::filesystem::path> plugin_path;
};

struct RunOptions {
  std::filesystem::path file;
  std::filesystem::path out;
  std::vector<std::string> overrides;
  unsigned jobs = 0;  // 0: all cores
  bool lanes = true;  // --lanes off: every run alone (RunnerOptions::lanes)
  bool quiet = false;
  long max_runs = 100000;
  bool reduced = false;  // apply the file's [reduced] overrides (CI)
  std::string title;     // suite: the front page's heading
  bool resume = false;   // continue a killed run from its result store
  std::string shard;     // "K/N": run every N-th chunk from K into a store of its own
  std::vector<std::filesystem::path> plugin_path;  // run: the --plugin-path given, for the command that resumes it
  std::filesystem::path junit;  // run, suite: --junit FILE (ci_formats.hpp)
};

struct DescribeOptions {
  std::string name;       // a plugin, or empty with `all`
  bool all = false;       // every plugin on the path
  bool sections = false;  // the declared sections of an experiment file ([experiment], [model], [metrics])
  std::string docs;       // a generated table of the docs: plugins, sections, plugin-kinds, linearity, output-files
  bool json = false, markdown = false;
};

struct CheckPluginOptions {
  std::filesystem::path file;           // the plugin library
  std::vector<std::string> overrides;   // --set: KEY=VALUE for the plugin, or SECTION.KEY=VALUE for the context
  bool json = false;
  long samples = 200;                   // of each driven run
  std::uint64_t seed = 1;
};

// What one experiment run produced (for the suite's front page).
struct RunOutcome {
  int exit_code = 0;
  std::string name, figure, caption;
  std::filesystem::path dir;
  std::vector<std::string> pngs;
  nlohmann::json expectations;  // the summary's verdicts
  std::size_t failed_runs = 0, runs = 0;
  // "exact: stability changes along …": what run prints, and suite beneath its experiment's line
  std::vector<std::string> boundary_lines;
  double seconds = 0.0;       // the whole experiment, with its report
  std::string first_failure{};  // of a failed run: its message and cell (ci_formats.hpp)
};

int command_run(const RunOptions& opt, const CommonOptions& common);
int command_validate(const RunOptions& opt, const CommonOptions& common);
int command_plugins(bool json, const CommonOptions& common);
int command_describe(const DescribeOptions& opt, const CommonOptions& common);
// `delaylab check-plugin FILE.so`: 0 every check passed (or was skipped), 1 one failed.
int command_check_plugin(const CheckPluginOptions& opt, const CommonOptions& common);
int command_examples(const CommonOptions& common);
// <prefix>/share/delaylab/examples of the running program (the build tree has a copy).
std::filesystem::path examples_folder();
// analyze on a grid: the cell(s) to analyse in full (none: a line for every cell).
struct AnalyzeSelection {
  std::optional<long> cell;        // --cell N
  std::vector<std::string> where;  // --where axis=value, repeatable
};
int command_analyze(const RunOptions& opt, bool json, const AnalyzeSelection& select, const CommonOptions& common);
// `delaylab tune EXP.toml`: the [tune] section on each cell (tune_cmd.cpp).
int command_tune(const RunOptions& opt, const CommonOptions& common);
int command_suite(const std::filesystem::path& dir, const RunOptions& opt, const CommonOptions& common);
// `delaylab merge OUT STORE...`: the outputs of the grid whose shards' result stores are given.
// `delaylab diff BASELINE NEW` (diff_cmd.cpp): 0 no significant change, 1 changes within the
// tolerances, 3 a claim flipped, a tolerance exceeded or a cell became unstable or failed.
struct DiffOptions {
  std::filesystem::path baseline, now, out;
  std::vector<std::string> tolerances;  // METRIC=P%
  double exact_tolerance = 1e-9;        // relative, for exact metrics
  bool allow_different = false, quiet = false;
};
int command_diff(const DiffOptions& opt, const CommonOptions& common);
int command_merge(const std::filesystem::path& out, const std::vector<std::filesystem::path>& stores,
                  const RunOptions& opt, const CommonOptions& common);

}  // namespace delaylab::cli

namespace delaylab {
class PluginRegistry;
}

namespace delaylab::cli {
// Runs one experiment file and writes its outputs (command_run's body): as
// a generation of its own in opt.out (default out/<name>), or, given `into`,
// into that folder of a caller's generation (the suite's).
RunOutcome run_experiment(const RunOptions& opt, const PluginRegistry& registry,
                          const std::filesystem::path* into = nullptr);

}  // namespace delaylab::cli
