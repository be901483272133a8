// What the signal tests share (output_test.cpp, cluster_test.cpp): a
// delaylab child process to signal, and an output folder's generation with
// what differs from one run to the next taken out, to compare folders.
#pragma once

#include "cli_runner.hpp"

#include <nlohmann/json.hpp>

#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace itest {

// Whether a user other than the owner can reach `p` (every folder above it
// searchable by others): a clone under a private folder (mktemp -d) is not.
inline bool others_can_reach(std::filesystem::path p) {
  for (p = std::filesystem::absolute(p);; p = p.parent_path()) {
    if ((std::filesystem::status(p).permissions() & std::filesystem::perms::others_exec) == std::filesystem::perms::none)
      return false;
    if (p == p.parent_path()) return true;
  }
}

// A delaylab child (or `program`'s) that the test can signal: stdout goes to
// /dev/null and stderr to a file; SIGINT and SIGTERM have their default
// actions in it (a background job's ignored SIGINT is not inherited); `uid`
// >= 0 runs it as that user.
struct Child {
  pid_t pid = -1;
  fs::path err_file;
  int status = 0;

  Child(const std::vector<std::string>& args, const fs::path& scratch, int uid = -1, const fs::path& program = {}) {
    static int counter = 0;
    err_file = scratch / ("child-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".err");
    std::vector<std::string> argv_s{program.empty() ? cli_path().string() : program.string()};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      const int fo = ::open("/dev/null", O_WRONLY);
      const int fe = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
      if (fo < 0 || fe < 0 || ::dup2(fo, 1) < 0 || ::dup2(fe, 2) < 0 || ::chdir(scratch.c_str()) != 0) ::_exit(127);
      ::signal(SIGINT, SIG_DFL);
      ::signal(SIGTERM, SIG_DFL);
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      ::unsetenv("DELAYLAB_PLUGIN_PATH");
      if (uid >= 0 && (::setgid(static_cast<gid_t>(uid)) != 0 || ::setuid(static_cast<uid_t>(uid)) != 0)) ::_exit(125);
      ::execv(argv[0], argv.data());
      ::_exit(126);
    }
  }
  void signal(int s) const { ::kill(pid, s); }
  // The raw wait status.
  int wait() {
    while (::waitpid(pid, &status, 0) < 0) REQUIRE(errno == EINTR);
    return status;
  }
  int exit_code() const { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }
  std::string err() const { return read_text(err_file); }
};

// The folder's files, relative to it (folders as "name/"), with what differs
// from one run of an experiment to the next taken out: the timings (timings.json
// and index.html's line), and the bytes of the result store (its pages depend
// on the order chunks finished in; the outputs derived from it are compared).
// summary.json is compared byte for byte.
inline std::map<std::string, std::string> generation_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  if (!fs::exists(dir)) return out;
  static const std::regex seconds(R"(; the runs took [^<]+\.</p>)");
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_directory()) {
      out[rel + "/"] = "";
      continue;
    }
    if (e.path().filename() == "results.sqlite") {
      out[rel] = "(result store)";
      continue;
    }
    if (e.path().filename() == "timings.json") {
      nlohmann::json j = nlohmann::json::parse(read_text(e.path()));  // a torn file would throw here
      out[rel] = j.contains("seconds") ? "(timings)" : "(timings without seconds)";
      continue;
    }
    std::string text = read_text(e.path());
    if (rel == "summary.json" || rel.ends_with("/summary.json")) {
      if (!nlohmann::json::accept(text)) throw std::runtime_error(rel + ": not JSON (torn?)");
    } else if (rel == "index.html" || rel.ends_with("/index.html")) {
      text = std::regex_replace(text, seconds, "; T s.</p>");
    }
    out[rel] = text;
  }
  return out;
}

// Entries of `dir` itself (not recursive).
inline std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}


// Waits until `p` exists (the run has taken its lock and started its staging folder).
inline bool appears(const fs::path& p, std::chrono::seconds limit = std::chrono::seconds(60)) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!fs::exists(p)) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace itest
