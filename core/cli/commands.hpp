// The subcommands of the delaylab CLI, one function each.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace delaylab::cli {

inline constexpr int exit_ok = 0;
inline constexpr int exit_run_failed = 1;
inline constexpr int exit_bad_input = 2;
inline constexpr int exit_expectation_failed = 3;

struct CommonOptions {
  std::vector<std::filesystem::path> plugin_path;
};

struct RunOptions {
  std::filesystem::path file;
  std::filesystem::path out;
  std::vector<std::string> overrides;
  unsigned jobs = 0;  // 0: all cores
  bool quiet = false;
  long max_runs = 100000;
};

int command_run(const RunOptions& opt, const CommonOptions& common);
int command_validate(const RunOptions& opt, const CommonOptions& common);
int command_plugins(bool json, const CommonOptions& common);
int command_describe(const std::string& name, const CommonOptions& common);
int command_analyze(const RunOptions& opt, bool json, const CommonOptions& common);

}  // namespace delaylab::cli
