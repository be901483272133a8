#include "cli_runner.hpp"

#include <catch2/catch.hpp>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace itest {

namespace {
fs::path scratch_root() { return fs::path(DELAYLAB_ITEST_SCRATCH_DIR); }
}  // namespace

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CliResult run(const fs::path& program, const std::vector<std::string>& args, const EnvChanges& env,
              const fs::path& cwd) {
  const fs::path dir = cwd.empty() ? scratch_root() : cwd;
  fs::create_directories(dir);
  static int counter = 0;
  const std::string stem = "capture-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const fs::path out_file = scratch_root() / (stem + ".out");
  const fs::path err_file = scratch_root() / (stem + ".err");

  // Everything the child needs is prepared before fork(): after it, only
  // async-signal-safe calls (and setenv, fine in this single-threaded test).
  std::vector<std::string> argv_s{program.string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  EnvChanges changes = env;
  bool path_given = false;
  for (const auto& [k, v] : env) path_given = path_given || k == "DELAYLAB_PLUGIN_PATH";
  if (!path_given) changes.emplace_back("DELAYLAB_PLUGIN_PATH", std::nullopt);

  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int fo = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int fe = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fo < 0 || fe < 0 || ::dup2(fo, 1) < 0 || ::dup2(fe, 2) < 0 || ::chdir(dir.c_str()) != 0) ::_exit(127);
    for (const auto& [k, v] : changes) {
      if (v)
        ::setenv(k.c_str(), v->c_str(), 1);
      else
        ::unsetenv(k.c_str());
    }
    ::execv(argv[0], argv.data());
    ::_exit(126);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_text(out_file);
  r.err = read_text(err_file);
  std::error_code ec;
  fs::remove(out_file, ec);
  fs::remove(err_file, ec);
  INFO("command: " << argv_s[0] << " ... (" << args.size() << " arguments)");
  REQUIRE(r.exit_code != 126);  // exec failed: the program path is wrong
  REQUIRE(r.exit_code != 127);  // the child could not set up its output files
  return r;
}

CliResult delaylab(const std::vector<std::string>& args, const EnvChanges& env, const fs::path& cwd) {
  return run(cli_path(), args, env, cwd);
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = scratch_root() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path cli_path() { return fs::path(DELAYLAB_CLI); }
fs::path builtin_plugin_dir() { return fs::path(DELAYLAB_PLUGIN_DIR); }
fs::path source_dir() { return fs::path(DELAYLAB_ITEST_SOURCE_DIR); }
fs::path plugin_case_dir(const std::string& name) { return fs::path(DELAYLAB_ITEST_PLUGIN_CASES) / name; }
fs::path plugin_case_file(const std::string& name) {
  std::vector<fs::path> libs;
  for (const auto& e : fs::directory_iterator(plugin_case_dir(name)))
    if (e.path().extension() == ".so") libs.push_back(e.path());
  INFO("test plugin folder " << plugin_case_dir(name).string());
  REQUIRE(libs.size() == 1);
  return libs.front();
}
fs::path bad_experiment(const std::string& file) { return source_dir() / "bad_experiments" / file; }
fs::path experiment(const std::string& file) { return source_dir() / "experiments" / file; }

int line_of(const fs::path& file, const std::string& needle) {
  std::ifstream in(file);
  REQUIRE(in.good());
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line[first] == '#') continue;  // comments describe the case
    if (line.find(needle) != std::string::npos) return n;
  }
  FAIL("'" << needle << "' is not in " << file.string());
  return 0;
}

std::vector<fs::path> files_under(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (!e.is_directory()) out.push_back(e.path());
  return out;
}

}  // namespace itest
