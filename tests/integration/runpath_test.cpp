// Nothing in the working folder runs inside delaylab: a library there named
// like one the CLI, our libraries or our plugins need (ours, OpenCV's, libc)
// is never loaded, because every RUNPATH we build is $ORIGIN-based
// (tests/integration/check_runpaths.sh checks the entries themselves). The
// stand-in is a library whose constructor leaves a marker file; with one under
// every needed name, the CLI must work as usual and leave no marker (a
// stand-in that is loaded leaves the marker, or, lacking the real library's
// symbols, makes the dynamic linker end the process with 127).
// And what the CLI loads at all: few libraries, and the report library (with
// OpenCV) only for the commands that check or draw plots.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>

#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace {

// The DT_NEEDED names of one ELF file, from readelf.
std::set<std::string> needed_by(const fs::path& file) {
  const auto r = itest::run(DELAYLAB_READELF, {"-d", file.string()});
  REQUIRE(r.exit_code == 0);
  std::set<std::string> names;
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) {
    if (line.find("(NEEDED)") == std::string::npos) continue;
    const auto open = line.find('['), close = line.rfind(']');
    if (open != std::string::npos && close > open) names.insert(line.substr(open + 1, close - open - 1));
  }
  return names;
}

// What the CLI, our libraries and the built-in plugins need.
std::set<std::string> needed_names() {
  std::set<std::string> names = needed_by(itest::cli_path());
  for (const fs::path& dir : {fs::path(DELAYLAB_BUILD_LIB_DIR), itest::builtin_plugin_dir()})
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && !e.is_symlink() && e.path().string().find(".so") != std::string::npos)
        names.merge(needed_by(e.path()));
  return names;
}

}  // namespace

TEST_CASE("runpath: a library in the working folder named like one delaylab needs never runs", "[runpath][cli]") {
  const fs::path marker_lib = itest::plugin_case_file("constructor_marker");
  const std::set<std::string> names = needed_names();
  INFO(names.size() << " needed names");
  for (const char* must : {"libdelaylab_core.so.0.1", "libdelaylab_plugin_api.so.0.1", "libc.so.6"})
    REQUIRE(names.count(must) == 1);

  const fs::path dir = itest::fresh_dir("runpath_cwd");
  const fs::path marker = dir / "constructor_ran";
  const itest::EnvChanges env{{"DELAYLAB_ITEST_MARKER", marker.string()}};

  // Control: the stand-in, loaded, does leave its marker.
  (void)itest::delaylab({"--version"}, {{"DELAYLAB_ITEST_MARKER", marker.string()},
                                     {"LD_PRELOAD", marker_lib.string()}}, dir);
  REQUIRE(fs::exists(marker));
  fs::remove(marker);

  for (const auto& name : names) fs::copy_file(marker_lib, dir / name);
  std::ofstream(dir / "plotted.toml") << itest::read_text(itest::experiment("good.toml"))
                                      << "\n[[plot]]\nname = \"ts\"\nkind = \"timeseries\"\n";

  SECTION("--version") {
    const auto r = itest::delaylab({"--version"}, env, dir);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 0);
    CHECK(r.out.rfind("delaylab ", 0) == 0);
  }
  SECTION("plugins, which loads every built-in plugin") {
    const auto r = itest::delaylab({"plugins"}, env, dir);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 0);
    CHECK(r.out.find("smith") != std::string::npos);
  }
  SECTION("run, which draws a plot") {
    const auto r = itest::delaylab({"run", "plotted.toml", "--out", "out", "-q"}, env, dir);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 0);
    CHECK(fs::is_regular_file(dir / "out" / "ts.png"));
  }
  CHECK_FALSE(fs::exists(marker));
}

namespace {

// The shared objects the dynamic linker loaded for `delaylab args...`, from
// its own account (LD_DEBUG=files goes to stderr).
std::set<std::string> loaded_by(const std::vector<std::string>& args, const fs::path& cwd) {
  const auto r = itest::delaylab(args, {{"LD_DEBUG", "files"}}, cwd);
  REQUIRE(r.exit_code == 0);
  std::set<std::string> files;
  std::istringstream in(r.err);
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find("file=");
    if (at == std::string::npos) continue;
    const auto end = line.find_first_of(" \t[", at);
    files.insert(line.substr(at + 5, end - at - 5));
  }
  return files;
}

bool any_contains(const std::set<std::string>& files, const std::string& part) {
  for (const auto& f : files)
    if (f.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("runpath: --version and plugins load few libraries and no OpenCV, a run that draws loads it",
          "[runpath][cli]") {
  const fs::path dir = itest::fresh_dir("loaded_libraries");
  std::ofstream(dir / "plotted.toml") << itest::read_text(itest::experiment("good.toml"))
                                      << "\n[[plot]]\nname = \"ts\"\nkind = \"timeseries\"\n";
  const auto version = loaded_by({"--version"}, dir);
  INFO("--version loaded " << version.size() << " files");
  CHECK(version.size() < 40);
  CHECK(any_contains(version, "libdelaylab_core"));
  CHECK_FALSE(any_contains(version, "opencv"));
  CHECK_FALSE(any_contains(version, "libdelaylab_report"));
  CHECK_FALSE(any_contains(loaded_by({"plugins"}, dir), "opencv"));
  const auto run = loaded_by({"run", "plotted.toml", "--out", "out", "-q"}, dir);
  CHECK(any_contains(run, "libdelaylab_report.so"));
  CHECK(any_contains(run, "libopencv_imgproc"));
  CHECK(any_contains(run, "libfreetype"));
  CHECK(any_contains(run, "libharfbuzz"));
  CHECK_FALSE(any_contains(run, "libopencv_freetype"));  // the text is FreeType's and HarfBuzz's (reports/src/font_face.hpp)
  CHECK(fs::is_regular_file(dir / "out" / "ts.png"));
}
