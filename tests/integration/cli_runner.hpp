// Helpers of the integration tests: run the delaylab CLI as a child process
// and capture its exit code, stdout and stderr; fresh scratch folders; the
// paths of the build under test (from compile definitions set in
// tests/integration/CMakeLists.txt).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace itest {

namespace fs = std::filesystem;

struct CliResult {
  int exit_code = -1;  // the child's exit status; -1 if it did not exit normally (a crash)
  std::string out, err;
};

// Environment changes for the child: a value sets the variable, nullopt unsets it.
// DELAYLAB_PLUGIN_PATH is always unset unless given here, so that a developer's
// own setting cannot change a test's outcome.
using EnvChanges = std::vector<std::pair<std::string, std::optional<std::string>>>;

// Runs `program args...` in `cwd` (the scratch root when empty).
CliResult run(const fs::path& program, const std::vector<std::string>& args, const EnvChanges& env = {},
              const fs::path& cwd = {});
// Runs the delaylab CLI of the build under test.
CliResult delaylab(const std::vector<std::string>& args, const EnvChanges& env = {}, const fs::path& cwd = {});

// An empty folder for one test, under the build tree (removed and re-made).
fs::path fresh_dir(const std::string& name);

// The paths of the build under test.
fs::path cli_path();          // the delaylab executable
fs::path builtin_plugin_dir();  // the build's plugin folder
fs::path source_dir();        // tests/integration in the source tree
fs::path plugin_case_dir(const std::string& name);  // one broken test plugin's folder
fs::path plugin_case_file(const std::string& name);  // the one *.so file in that folder
fs::path bad_experiment(const std::string& file);   // tests/integration/bad_experiments/<file>
fs::path experiment(const std::string& file);       // tests/integration/experiments/<file>

// The 1-based number of the first line of `file` that contains `needle`,
// comment lines skipped;
// fails the test when there is none. Expected line numbers are derived from
// the file itself, so editing a comment above does not break a test.
int line_of(const fs::path& file, const std::string& needle);

// Every regular file under `dir` (recursively); empty if `dir` does not exist.
std::vector<fs::path> files_under(const fs::path& dir);

std::string read_text(const fs::path& file);

}  // namespace itest
