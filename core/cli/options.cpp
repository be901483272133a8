#include "options.hpp"

#include "sizes.hpp"

#include <charconv>
#include <limits>

namespace delaylab::cli {

CLI::Validator whole_number(long lo, long hi) {
  const std::string range = std::to_string(lo) + " … " + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range](std::string& text) {
        long v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi)
          return "'" + text + "' is not a whole number in " + range;
        return std::string();
      },
      range);
}

void add_lanes_option(CLI::App& command, RunOptions& run) {
  command
      .add_option_function<std::string>(
          "--lanes", [&run](const std::string& v) { run.lanes = v == "on"; },
          "on (the default): replicates of a cell run four at a time in SIMD lanes, bit for bit as alone; "
          "off: every run alone (the same numbers, for checking)")
      ->check(CLI::IsMember({"on", "off"}));
}

void add_plugin_path_option(CLI::App& command, CommonOptions& common) {
  command.add_option("--plugin-path", common.plugin_path, "extra plugin folder or library (repeatable)");
}

CLI::App* add_run_command(CLI::App& app, const std::string& description, const std::string& jobs_help,
                          RunOptions& run, CommonOptions& common) {
  CLI::App* cmd = app.add_subcommand("run", description);
  cmd->add_option("experiment", run.file, "experiment file (TOML)")->required();
  cmd->add_option("--out", run.out, "output folder (default: out/<experiment name>)");
  cmd->add_option("--set", run.overrides, "override a parameter: path=value, e.g. predictor.alpha=0.5");
  cmd->add_option("--jobs,-j", run.jobs, jobs_help)->check(whole_number(0, delaylab::max_jobs));
  cmd->add_flag("--quiet,-q", run.quiet, "no progress output");
  add_lanes_option(*cmd, run);
  cmd->add_flag("--reduced", run.reduced, "apply the file's [reduced] overrides (fewer samples, for CI)");
  cmd->add_option("--max-runs", run.max_runs, "refuse grids with more runs than this (default 100000)")
      ->check(whole_number(1, std::numeric_limits<long>::max()));
  cmd->add_flag("--resume", run.resume,
                "continue a killed or stopped run from its result store (.NAME.partial/results.sqlite)");
  cmd->add_option("--shard", run.shard,
                  "K/N: run every N-th chunk of the grid from K into out/NAME.shard-K-of-N/results.sqlite "
                  "(combine them with merge)");
  cmd->add_option("--junit", run.junit, "also write the claims' verdicts as JUnit XML to FILE (for CI)");
  add_plugin_path_option(*cmd, common);
  return cmd;
}

}  // namespace delaylab::cli
