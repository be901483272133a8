// Tests that drive the CLI of this build: scratch folders in the build tree
// and child runs of `delaylab` (with DELAYLAB_PLUGIN_PATH unset, so a
// developer's setting cannot change a result).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace delaylab::test {

namespace fs = std::filesystem;

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh folder for one test, removed afterwards (kept when
// DELAYLAB_KEEP_TEST_SCRATCH is set, to look at what a test wrote).
struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::path(DELAYLAB_BINARY_DIR) / "test-scratch" / (name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    if (!std::getenv("DELAYLAB_KEEP_TEST_SCRATCH")) fs::remove_all(dir, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  fs::path write(const std::string& file, const std::string& text) const {
    std::ofstream(dir / file) << text;
    return dir / file;
  }
};

struct CliResult {
  int code = -1;  // the exit status; -1 if the child did not exit normally
  std::string out, err;
};

// Runs `delaylab ARGS` (ARGS already quoted for the shell).
inline CliResult run_cli(const Scratch& s, const std::string& args) {
  const fs::path out = s.dir / "stdout.txt", err = s.dir / "stderr.txt";
  const std::string cmd = "env -u DELAYLAB_PLUGIN_PATH '" + std::string(DELAYLAB_CLI) + "' " + args + " >'" +
                          out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

struct ExperimentRun {
  int code = -1;
  std::string err;
  fs::path out;            // DIR/<name>
  nlohmann::json summary;  // DIR/<name>/summary.json, if written
};

// Writes `text` as DIR/<name>.toml and runs `delaylab run FILE --out DIR/<name> -q`.
inline ExperimentRun run_experiment_text(const Scratch& s, const std::string& name, const std::string& text) {
  const fs::path file = s.write(name + ".toml", text);
  ExperimentRun r;
  r.out = s.dir / name;
  const CliResult c = run_cli(s, "run '" + file.string() + "' --out '" + r.out.string() + "' -q");
  r.code = c.code;
  r.err = c.err;
  if (fs::exists(r.out / "summary.json")) r.summary = nlohmann::json::parse(slurp(r.out / "summary.json"));
  return r;
}

}  // namespace delaylab::test
