// OutputGeneration (core/src/host/output/output_generation.hpp): a folder holds one
// generation, complete or untouched, whatever moment a writer is killed at;
// what killed writers leave is cleaned up by the next one; a second writer is
// refused; folders that delaylab did not write, and places that are not
// folders on a real file system, are refused before anything is written.
#include "output_generation.hpp"
#include "utf8.hpp"
#include "atomic_file.hpp"

#include "cli_support.hpp"

#include <delaylab/errors.hpp>

#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using delaylab::ConfigError;
using delaylab::OutputGeneration;
using delaylab::test::Scratch;
using delaylab::test::slurp;
namespace fs = std::filesystem;

namespace {

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

// Every entry under `dir`, relative to it, folders with a trailing /.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    out.insert(fs::relative(e.path(), dir).string() + (e.is_directory() ? "/" : ""));
  return out;
}

// One generation of `files` files, each holding `id`, committed.
void write_generation(const fs::path& target, int files, const std::string& id) {
  OutputGeneration g(target, "test");
  for (int i = 0; i < files; ++i) write(g.staging() / ("f" + std::to_string(i) + ".csv"), id + "\n" + std::string(4096, 'x'));
  g.commit();
}

std::string message_of(const fs::path& target) {
  try {
    OutputGeneration g(target, "test");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

namespace {
// Whether a user other than the owner can reach `p` (every folder above it
// searchable by others): a clone under a private folder (mktemp -d) is not.
inline bool others_can_reach(std::filesystem::path p) {
  for (p = std::filesystem::absolute(p);; p = p.parent_path()) {
    if ((std::filesystem::status(p).permissions() & std::filesystem::perms::others_exec) == std::filesystem::perms::none)
      return false;
    if (p == p.parent_path()) return true;
  }
}
}  // namespace

TEST_CASE("a commit replaces the folder as a whole", "[output]") {
  Scratch s("outgen_commit");
  const fs::path target = s.dir / "out" / "x";
  {
    OutputGeneration g(target, "run x");
    CHECK(g.staging() == fs::weakly_canonical(s.dir) / "out" / ".x.partial");
    write(g.staging() / "old-only.csv", "old");
    write(g.staging() / "traces" / "a.csv", "old");
    CHECK_FALSE(fs::exists(target));  // nothing is visible before the commit
    g.commit();
  }
  CHECK(listing(target) == std::set<std::string>{".delaylab-output", "old-only.csv", "traces/", "traces/a.csv"});
  CHECK_THAT(slurp(target / ".delaylab-output"), Catch::Contains("\"what\": \"run x\""));
  {
    OutputGeneration g(target, "run x");
    write(g.staging() / "new.csv", "new");
    CHECK(slurp(target / "old-only.csv") == "old");  // the previous generation until the commit
    g.commit();
  }
  // no file of the earlier generation is left in, nothing beside the folder but its lock
  CHECK(listing(target) == std::set<std::string>{".delaylab-output", "new.csv"});
  CHECK(listing(s.dir / "out") == std::set<std::string>{"x/", "x/.delaylab-output", "x/new.csv"});
}

TEST_CASE("without a commit the folder is untouched and the staging gone", "[output]") {
  Scratch s("outgen_discard");
  const fs::path target = s.dir / "x";
  write_generation(target, 3, "first");
  const auto before = listing(target);
  {
    OutputGeneration g(target, "test");
    write(g.staging() / "half.csv", "half");
  }
  CHECK(listing(target) == before);
  CHECK(slurp(target / "f0.csv").rfind("first\n", 0) == 0);
  CHECK_FALSE(fs::exists(s.dir / ".x.partial"));
}

TEST_CASE("a second writer of one folder is refused, and the lock never sticks", "[output]") {
  Scratch s("outgen_lock");
  const fs::path target = s.dir / "x";
  {
    OutputGeneration first(target, "test");
    const std::string msg = message_of(target);
    CHECK_THAT(msg, Catch::Contains("another delaylab process (pid " + std::to_string(::getpid()) + ")") &&
                        Catch::Contains("is writing this output folder"));
    CHECK(fs::is_directory(first.staging()));  // the refused writer did not touch the first one's work
  }
  // a writer killed while it holds the lock: the kernel releases it
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    try {
      OutputGeneration g(target, "test");
      write(g.staging() / "half.csv", "half");
      ::kill(::getpid(), SIGKILL);
    } catch (...) {
    }
    ::_exit(1);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(WIFSIGNALED(status));
  CHECK(fs::exists(s.dir / ".x.partial" / "half.csv"));  // what it left
  write_generation(target, 2, "next");
  CHECK_FALSE(fs::exists(s.dir / ".x.partial"));
  CHECK(listing(target).size() == 3);
}

TEST_CASE("leftovers of killed writers are cleared, a half-done swap is finished", "[output]") {
  Scratch s("outgen_leftovers");
  const fs::path target = s.dir / "x";
  write(s.dir / ".x.partial" / "a.csv", "unfinished");
  write(s.dir / ".x.swap" / ".delaylab-output", R"({"format": "delaylab-output 2", "files": ["done.csv"]})");
  write(s.dir / ".x.swap" / "done.csv", "finished, not yet in place");
  write(s.dir / ".x.old" / ".delaylab-output", R"({"format": "delaylab-output 2", "files": ["b.csv"]})");
  write(s.dir / ".x.old" / "b.csv", "replaced");
  {
    OutputGeneration g(target, "test");
    // NAME was missing beside a finished .NAME.swap: a commit killed between its renames
    CHECK(slurp(target / "done.csv") == "finished, not yet in place");
    CHECK_FALSE(fs::exists(s.dir / ".x.swap"));
    CHECK_FALSE(fs::exists(s.dir / ".x.old"));
    CHECK(fs::is_empty(g.staging()));
    g.commit();
  }
  // with NAME in place, a .NAME.swap is the replaced generation: removed
  write(s.dir / ".x.swap" / ".delaylab-output", R"({"format": "delaylab-output 2", "files": ["stale.csv"]})");
  write(s.dir / ".x.swap" / "stale.csv", "replaced");
  write_generation(target, 1, "last");
  CHECK(listing(s.dir) == std::set<std::string>{"x/", "x/.delaylab-output", "x/f0.csv"});
}

TEST_CASE("what is not a delaylab folder is refused before anything is written", "[output]") {
  Scratch s("outgen_refused");
  write(s.dir / "file", "a file");
  CHECK_THAT(message_of(s.dir / "file"), Catch::Contains("exists and is not a folder"));
  CHECK_THAT(message_of(s.dir / "file" / "x"), Catch::Contains("lies under " + (s.dir / "file").string() + ", which is not a folder"));
  CHECK_THAT(message_of("/proc/delaylab-test"), Catch::Contains("lies on a kernel interface file system"));
  CHECK_THAT(message_of("/proc/self"), Catch::Contains("lies on a kernel interface file system"));
  CHECK_THAT(message_of("/sys/kernel/x"), Catch::Contains("lies on a kernel interface file system"));
  CHECK_THAT(message_of("/"), Catch::Contains("name a folder of its own"));
  CHECK_THAT(message_of(s.dir / std::string(250, 'n')), Catch::Contains("longer than 245 bytes"));
  // a user's folder: the outputs would replace it as a whole
  write(s.dir / "papers" / "draft.tex", "precious");
  write(s.dir / "papers" / "summary.json", "{}");
  CHECK_THAT(message_of(s.dir / "papers"), Catch::Contains("is not delaylab's output folder") &&
                                               Catch::Contains("no .delaylab-output") &&
                                               Catch::Contains("would be lost: draft.tex, summary.json"));
  CHECK(listing(s.dir) == std::set<std::string>{"file", "papers/", "papers/draft.tex", "papers/summary.json"});
}

TEST_CASE("an empty folder, or one whose marker lists all of it, is replaced, and nothing else is", "[output]") {
  Scratch s("outgen_ownership");
  fs::create_directories(s.dir / "empty");
  write_generation(s.dir / "empty", 1, "g");
  CHECK(fs::exists(s.dir / "empty" / ".delaylab-output"));
  CHECK_THAT(slurp(s.dir / "empty" / ".delaylab-output"), Catch::Contains("\"format\": \"delaylab-output 2\""));
  // a suite folder of an earlier version (no marker): refused, and left as it was
  write(s.dir / "suite" / "index.html", "<html>");
  write(s.dir / "suite" / "fig1" / "summary.json", "{}");
  write(s.dir / "suite" / "fig1" / "traces" / "cell0_rep0.csv", "");
  const auto legacy = listing(s.dir / "suite");
  CHECK_THAT(message_of(s.dir / "suite"), Catch::Contains("is not delaylab's output folder") &&
                                              Catch::Contains("would be lost: fig1/, index.html") &&
                                              Catch::Contains("remove the folder yourself"));
  CHECK(listing(s.dir / "suite") == legacy);
  // an earlier marker without the list of files: refused too
  write(s.dir / "old" / ".delaylab-output", R"({"tool":"delaylab","version":"0.1.0","what":"run x"})");
  write(s.dir / "old" / "cells.csv", "");
  CHECK_THAT(message_of(s.dir / "old"), Catch::Contains("would be lost: .delaylab-output, cells.csv"));
  // a generation of ours with a file added, a listed file made a link, or a folder added
  write_generation(s.dir / "mine", 2, "g");
  write(s.dir / "mine" / "notes.txt", "mine");
  CHECK_THAT(message_of(s.dir / "mine"), Catch::Contains("holds files that delaylab did not write") &&
                                             Catch::Contains("would be lost: notes.txt;"));
  fs::remove(s.dir / "mine" / "notes.txt");
  fs::remove(s.dir / "mine" / "f1.csv");
  fs::create_symlink(s.dir / "empty" / "f0.csv", s.dir / "mine" / "f1.csv");
  CHECK_THAT(message_of(s.dir / "mine"), Catch::Contains("would be lost: f1.csv;"));
  fs::remove(s.dir / "mine" / "f1.csv");
  write(s.dir / "mine" / "data" / "a" / "b.csv", "");
  CHECK_THAT(message_of(s.dir / "mine"), Catch::Contains("would be lost: data/;"));
  CHECK(fs::exists(s.dir / "mine" / "data" / "a" / "b.csv"));
  fs::remove_all(s.dir / "mine" / "data");
  write_generation(s.dir / "mine", 1, "h");  // what it listed, less a file: still its own
  CHECK(listing(s.dir / "mine") == std::set<std::string>{".delaylab-output", "f0.csv"});
}

TEST_CASE("a file put into the folder while the run ran is not lost at the commit", "[output]") {
  Scratch s("outgen_late_file");
  const fs::path target = s.dir / "x";
  write_generation(target, 1, "first");
  OutputGeneration g(target, "test");
  write(g.staging() / "new.csv", "new");
  write(target / "added-meanwhile.txt", "mine");
  CHECK_THROWS_WITH(g.commit(), Catch::Contains("would be lost: added-meanwhile.txt"));
  CHECK(slurp(target / "added-meanwhile.txt") == "mine");
  CHECK(slurp(target / "f0.csv").rfind("first\n", 0) == 0);
}

TEST_CASE("links planted beside the output are refused, never followed", "[output]") {
  Scratch s("outgen_links");
  const fs::path target = s.dir / "x";
  write(s.dir / "victim", "precious");
  for (const std::string beside : {".x.lock", ".x.partial", ".x.swap", ".x.old"}) {
    INFO(beside);
    fs::create_symlink(s.dir / "victim", s.dir / beside);
    CHECK_THAT(message_of(target), Catch::Contains(beside) && Catch::Contains("symbolic link"));
    CHECK(fs::is_symlink(s.dir / beside));
    fs::remove(s.dir / beside);
  }
  // a hard link as the lock file would truncate the other name's file
  fs::create_hard_link(s.dir / "victim", s.dir / ".x.lock");
  CHECK_THAT(message_of(target), Catch::Contains("a hard link to another file"));
  fs::remove(s.dir / ".x.lock");
  // a link to a folder as the staging folder: nothing is written through it
  fs::create_directories(s.dir / "elsewhere");
  fs::create_directory_symlink(s.dir / "elsewhere", s.dir / ".x.partial");
  CHECK_THAT(message_of(target), Catch::Contains("symbolic link"));
  fs::remove(s.dir / ".x.partial");
  CHECK(slurp(s.dir / "victim") == "precious");
  CHECK(fs::is_empty(s.dir / "elsewhere"));
  CHECK(listing(s.dir) == std::set<std::string>{"elsewhere/", "victim"});
}

TEST_CASE("a relative output from a deleted working folder is refused at once", "[output]") {
  Scratch s("outgen_cwd");
  const fs::path gone = s.dir / "gone";
  fs::create_directories(gone);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    ::alarm(5);  // a hang is a failure, not a stuck test
    if (::chdir(gone.c_str()) != 0 || ::rmdir(gone.c_str()) != 0) ::_exit(10);
    const std::string msg = message_of("out/x");
    ::_exit(msg.find("the working folder no longer exists") != std::string::npos ? 0 : 11);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
}

TEST_CASE("a folder it cannot write in is refused", "[output]") {
  Scratch s("outgen_unwritable");
  fs::create_directories(s.dir / "ro");
  fs::permissions(s.dir / "ro", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                    fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  // root writes anywhere: the check runs as nobody in a child, who must reach the folder
  if (::geteuid() == 0 && !others_can_reach(s.dir)) {
    WARN("skipped: nobody cannot reach " << s.dir << " (a private folder above it)");
    return;
  }
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(10);
    const std::string msg = message_of(s.dir / "ro" / "x");
    ::_exit(msg.find("cannot write in " + (s.dir / "ro").string()) != std::string::npos &&
                    msg.find("Permission denied") != std::string::npos
                ? 0
                : 11);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(fs::is_empty(s.dir / "ro"));
}

// Writers killed at random moments (a few hundred times, each mid-way through
// a generation of 20 files): the folder always holds exactly one complete
// generation, every file of it from the same writer's same generation.
TEST_CASE("SIGKILL at any moment leaves one complete generation", "[output][signals]") {
  Scratch s("outgen_kill");
  const fs::path target = s.dir / "x";
  constexpr int files = 20;
  write_generation(target, files, "initial");
  std::mt19937 rng(20240611);
  std::uniform_int_distribution<int> delay_us(0, 12000);
  std::map<std::string, int> seen;  // which generation the folder held after each kill
  for (int round = 0; round < 250; ++round) {
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {  // generations one after the other until killed
      try {
        for (int g = 0;; ++g) write_generation(target, files, std::to_string(round) + "." + std::to_string(g));
      } catch (...) {
      }
      ::_exit(1);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(child, SIGKILL);
    int status = 0;
    REQUIRE(::waitpid(child, &status, 0) == child);
    REQUIRE(WIFSIGNALED(status));  // it did not stop on an error of its own

    std::set<std::string> ids;
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(target)) {
      const std::string name = e.path().filename().string();
      if (name == ".delaylab-output") continue;
      ++n;
      const std::string text = slurp(e.path());
      ids.insert(text.substr(0, text.find('\n')));
    }
    INFO("round " << round);
    REQUIRE(fs::exists(target / ".delaylab-output"));
    REQUIRE(n == files);
    REQUIRE(ids.size() == 1);
    ++seen[*ids.begin() == "initial" ? "initial" : "a later one"];
  }
  // the last writer's leftovers are cleared by the next
  write_generation(target, 1, "final");
  CHECK(listing(s.dir) == std::set<std::string>{"x/", "x/.delaylab-output", "x/f0.csv"});
  // both sides of the race were hit
  CHECK(seen["a later one"] > 0);
}

TEST_CASE("a name must be UTF-8 text, and bytes that are not are shown as backslash-x and two hex digits", "[output][utf8]") {
  using delaylab::is_utf8;
  using delaylab::output_name_problem;
  using delaylab::shown_bytes;
  CHECK(output_name_problem("smith pi (α = 0.5)").empty());
  CHECK_THAT(output_name_problem("exp\xfe"), Catch::Contains("not UTF-8"));
  for (const std::string bad : {"\xff", "\xc0\xaf" /* overlong / */, "\xed\xa0\x80" /* a surrogate */,
                                "\xf4\x90\x80\x80" /* above U+10FFFF */, "caf\xc3" /* cut short */})
    CHECK_FALSE(is_utf8(bad));
  for (const std::string good : {"", "ascii", "α", "€", "\xf0\x9f\x98\x80", "\xf4\x8f\xbf\xbf"}) CHECK(is_utf8(good));
  CHECK(shown_bytes("caf\xe9.toml") == "caf\\xE9.toml");
  CHECK(shown_bytes("α\xff") == "α\\xFF");
  CHECK(shown_bytes("plain") == "plain");
  CHECK(is_utf8(shown_bytes("\xc0\xaf\xed\xa0\x80")));
}

TEST_CASE("a link planted in a killed run's staging folder is refused by --resume", "[output]") {
  Scratch s("outgen_resume_link");
  write(s.dir / "victim", "precious");
  write(s.dir / ".x.partial" / "results.sqlite", "");
  fs::create_symlink(s.dir / "victim", s.dir / ".x.partial" / "results.sqlite-journal");
  try {
    OutputGeneration g(s.dir / "x", "test", true);
    FAIL("resumed");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("cannot resume") && Catch::Contains("results.sqlite-journal is a symbolic link"));
  }
  CHECK(slurp(s.dir / "victim") == "precious");
  CHECK(fs::is_symlink(s.dir / ".x.partial" / "results.sqlite-journal"));
}

TEST_CASE("a link planted at a temporary file's name is neither followed nor removed", "[output]") {
  Scratch s("atomic_file_link");
  write(s.dir / "victim", "precious");
  // the temporary's name is the target's with .tmp-PID-N: plant every N this process could use next
  for (int n = 0; n < 2000; ++n)
    fs::create_symlink(s.dir / "victim", s.dir / ("cells.csv.tmp-" + std::to_string(::getpid()) + "-" + std::to_string(n)));
  CHECK_THROWS_WITH(delaylab::write_file_atomically(s.dir / "cells.csv", "x"),
                    Catch::Contains("cannot create its temporary file") && Catch::Contains("File exists"));
  CHECK(slurp(s.dir / "victim") == "precious");
  CHECK_FALSE(fs::exists(s.dir / "cells.csv"));
}
