// The plugin loader against real libraries, broken ones included (gz-plugin's
// test/plugins/BadPlugin*): each test plugin is built by this test suite into
// its own folder (tests/integration/CMakeLists.txt), so each test can point
// the loader at exactly one of them. Tested twice: through the C++ API
// (PluginRegistry), and through the CLI: a library named on the plugin path
// that is refused is an error (exit code 2 and a message on stderr that names
// the file and says what is wrong); one found in a folder is skipped with a
// warning naming it, and the rest load.
#include "cli_runner.hpp"

#include "elf_symbols.hpp"
#include "loader.hpp"

#include <delaylab/plugin.hpp>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>

using namespace delaylab;
using Catch::Matchers::Contains;
using Catch::Matchers::EndsWith;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

// The message of the exception `f` throws; fails the test if it throws
// nothing or something other than E.
template <class E, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    FAIL("threw the wrong exception type: " << e.what());
  }
  FAIL("threw nothing");
  return {};
}

std::vector<std::string> names_of_kind(const PluginRegistry& reg, PluginKind kind) {
  std::vector<std::string> names;
  for (const PluginEntry* e : reg.of_kind(kind)) names.push_back(e->name);
  return names;
}

bool same_file(const fs::path& a, const fs::path& b) { return fs::weakly_canonical(a) == fs::weakly_canonical(b); }

// How many times `needle` occurs in `text`.
std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++n;
  return n;
}

// The warnings that name `file`.
std::vector<std::string> warnings_naming(const PluginRegistry& reg, const fs::path& file) {
  std::vector<std::string> out;
  for (const auto& w : reg.warnings())
    if (w.rfind(file.string() + ": ", 0) == 0) out.push_back(w);
  return out;
}

// A folder holding what a stray plugin folder may hold: two good plugins
// (symlinks to built-ins), broken libraries, a FIFO, a symlink loop, a
// dangling symlink and a folder, all named *.so.
struct StrayFolder {
  fs::path dir;
  std::vector<fs::path> bad;
};
StrayFolder stray_folder(const std::string& name) {
  StrayFolder f{itest::fresh_dir(name), {}};
  fs::create_symlink(itest::builtin_plugin_dir() / "delaylab_pid.so", f.dir / "a_pid.so");
  fs::create_symlink(itest::builtin_plugin_dir() / "delaylab_step.so", f.dir / "b_step.so");
  for (const char* c : {"garbage", "no_symbol", "bad_abi", "constructor_marker"}) {
    f.bad.push_back(f.dir / ("c_" + std::string(c) + ".so"));
    fs::copy_file(itest::plugin_case_file(c), f.bad.back());
  }
  f.bad.push_back(f.dir / "d_fifo.so");
  REQUIRE(::mkfifo(f.bad.back().c_str(), 0644) == 0);
  f.bad.push_back(f.dir / "e_loop.so");
  fs::create_symlink(f.bad.back().filename(), f.bad.back());
  f.bad.push_back(f.dir / "f_dangling.so");
  fs::create_symlink("nowhere.so", f.bad.back());
  f.bad.push_back(f.dir / "g_folder.so");
  fs::create_directory(f.bad.back());
  return f;
}

// The marker file the constructor_marker library leaves when its code runs.
fs::path marker_file(const std::string& name) { return itest::fresh_dir(name) / "constructor_ran"; }

}  // namespace

// --------------------------------------------------------------------------
// C++ API

TEST_CASE("api: the default search path starts with the build's plugin folder, which holds the built-ins",
          "[loader][api]") {
  const auto path = PluginRegistry::search_path();
  REQUIRE_FALSE(path.empty());
  CHECK(same_file(path.front(), itest::builtin_plugin_dir()));
  const PluginRegistry reg = PluginRegistry::discover(path);
  for (const char* name : {"arx", "smith", "none", "pid", "step"}) {
    INFO("plugin " << name);
    const PluginEntry* e = reg.find_any(name);
    REQUIRE(e != nullptr);
    CHECK(same_file(e->file.parent_path(), itest::builtin_plugin_dir()));
  }
  CHECK(reg.find(PluginKind::predictor, "smith").kind == PluginKind::predictor);
  // no test plugin leaked into the build's plugin folder
  CHECK(reg.find_any("throwing_parameters") == nullptr);
}

TEST_CASE("api: a file named like a library that is not one is refused by name", "[loader][api]") {
  const fs::path file = itest::plugin_case_file("garbage");
  const std::string msg = message_of<PluginLoadError>([&] { PluginRegistry::discover({file}); });
  CHECK_THAT(msg, StartsWith(file.string() + ": not a loadable library (not an ELF file)"));
  CHECK(message_of<PluginLoadError>([&] {
          PluginRegistry reg;
          reg.load_file(file);
        }) == msg);
  // found in a folder, it is skipped with that message
  const PluginRegistry reg = PluginRegistry::discover({file.parent_path()});
  CHECK(reg.entries().empty());
  CHECK(reg.warnings() == std::vector<std::string>{msg + "; skipped"});
}

TEST_CASE("api: a library that is no plugin is refused without running its code", "[loader][api]") {
  const fs::path lib = itest::plugin_case_file("constructor_marker");
  const fs::path marker = marker_file("api_marker");
  REQUIRE(::setenv("DELAYLAB_ITEST_MARKER", marker.c_str(), 1) == 0);
  PluginRegistry reg;
  CHECK_THAT(message_of<PluginLoadError>([&] { reg.load_file(lib); }),
             Contains("not a delaylab plugin: no 'delaylab_plugin_descriptor' symbol"));
  const PluginRegistry found = PluginRegistry::discover({lib.parent_path()});
  CHECK(warnings_naming(found, lib).size() == 1);
  CHECK_FALSE(fs::exists(marker));
  // Control: loaded, the library does leave its marker.
  void* handle = ::dlopen(lib.c_str(), RTLD_NOW | RTLD_LOCAL);
  REQUIRE(handle != nullptr);
  CHECK(fs::exists(marker));
  ::unsetenv("DELAYLAB_ITEST_MARKER");
}

TEST_CASE("api: in a folder, what is not a plugin is skipped with one warning each, and the rest load",
          "[loader][api]") {
  const StrayFolder f = stray_folder("api_stray");
  const fs::path marker = marker_file("api_stray_marker");
  REQUIRE(::setenv("DELAYLAB_ITEST_MARKER", marker.c_str(), 1) == 0);
  const PluginRegistry reg = PluginRegistry::discover({f.dir, f.dir});  // given twice: still one warning each
  ::unsetenv("DELAYLAB_ITEST_MARKER");
  REQUIRE(reg.entries().size() == 2);
  CHECK(reg.find(PluginKind::controller, "pid").file == f.dir / "a_pid.so");
  CHECK(reg.find(PluginKind::disturbance, "step").file == f.dir / "b_step.so");
  CHECK(reg.warnings().size() == f.bad.size());
  for (const fs::path& bad : f.bad) {
    INFO(bad.string());
    const auto w = warnings_naming(reg, bad);
    REQUIRE(w.size() == 1);
    CHECK_THAT(w.front(), EndsWith("; skipped"));
  }
  CHECK_THAT(warnings_naming(reg, f.dir / "d_fifo.so").front(), Contains("a FIFO, not a library file"));
  CHECK_THAT(warnings_naming(reg, f.dir / "e_loop.so").front(), Contains("a symbolic link that does not lead to a file"));
  CHECK_THAT(warnings_naming(reg, f.dir / "f_dangling.so").front(), Contains("a symbolic link that does not lead to a file"));
  CHECK_THAT(warnings_naming(reg, f.dir / "g_folder.so").front(), Contains("a folder, not a library file"));
  CHECK_THAT(warnings_naming(reg, f.dir / "c_bad_abi.so").front(), Contains("built for plugin ABI version"));
  CHECK_FALSE(fs::exists(marker));
}

TEST_CASE("api: a FIFO, a symlink loop or a folder named as the library to load is an error, and no wait",
          "[loader][api]") {
  const StrayFolder f = stray_folder("api_stray_named");
  for (const char* name : {"d_fifo.so", "e_loop.so", "f_dangling.so", "g_folder.so"}) {
    INFO(name);
    const fs::path p = f.dir / name;
    PluginRegistry reg;
    CHECK_THAT(message_of<PluginLoadError>([&] { reg.load_file(p); }), StartsWith(p.string() + ": "));
  }
  // On the search path, the FIFO is a file that is no library; a link that
  // leads nowhere is a path entry that does not exist (a warning, as for a
  // folder of DELAYLAB_PLUGIN_PATH that does not exist).
  const fs::path fifo = f.dir / "d_fifo.so";
  CHECK(message_of<PluginLoadError>([&] { PluginRegistry::discover({fifo}); }) ==
        fifo.string() + ": a FIFO, not a library file");
  for (const char* name : {"e_loop.so", "f_dangling.so"}) {
    const PluginRegistry reg = PluginRegistry::discover({f.dir / name});
    CHECK(warnings_naming(reg, f.dir / name).size() == 1);
  }
  // The ELF reader itself opens a FIFO without waiting for a writer, and refuses it.
  CHECK_THROWS_WITH(elf_exports_symbol(f.dir / "d_fifo.so", descriptor_symbol), "not a regular file");
}

TEST_CASE("api: the ELF reader finds the descriptor in a stripped plugin, and not in other libraries",
          "[loader][api][elf]") {
  const fs::path smith = itest::builtin_plugin_dir() / "delaylab_smith.so";
  CHECK(elf_exports_symbol(smith, descriptor_symbol));
  CHECK_FALSE(elf_exports_symbol(smith, "delaylab_plugin_descripto"));  // a prefix is no match
  CHECK_FALSE(elf_exports_symbol(itest::plugin_case_file("no_symbol"), descriptor_symbol));
  CHECK_FALSE(elf_exports_symbol(itest::plugin_case_file("constructor_marker"), descriptor_symbol));
  // strip removes the static symbol table; the dynamic one, which dlsym reads, stays
  const fs::path stripped = itest::fresh_dir("api_stripped") / "delaylab_smith.so";
  const auto r = itest::run(DELAYLAB_STRIP, {"--strip-all", "-o", stripped.string(), smith.string()});
  REQUIRE(r.exit_code == 0);
  CHECK(elf_exports_symbol(stripped, descriptor_symbol));
  const PluginRegistry reg = PluginRegistry::discover({stripped});
  REQUIRE(reg.entries().size() == 1);
  CHECK(reg.entries().front()->name == "smith");
}

TEST_CASE("api: the ELF reader neither crashes nor hangs on truncated or mutated libraries", "[loader][api][elf]") {
  const std::string original = itest::read_text(itest::builtin_plugin_dir() / "delaylab_pid.so");
  REQUIRE(original.size() > 4096);
  const fs::path file = itest::fresh_dir("api_elf_mutations") / "mutated.so";
  std::size_t refused = 0, read = 0;
  auto check = [&](const std::string& bytes) {
    std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
    try {
      (void)elf_exports_symbol(file, descriptor_symbol);
      ++read;
    } catch (const std::runtime_error&) {
      ++refused;
    }
  };
  for (std::size_t n = 0; n < original.size(); n += 1 + n / 8) check(original.substr(0, n));  // truncated
  std::mt19937_64 rng(20260101);
  for (int i = 0; i < 400; ++i) {
    std::string bytes = original;
    // bytes of the ELF header and of the rest, garbled
    for (int k = 0; k < 8; ++k) {
      const std::size_t at = k < 2 ? rng() % 64 : rng() % bytes.size();
      bytes[at] = static_cast<char>(rng());
    }
    check(bytes);
  }
  check(std::string(1 << 16, '\0'));
  // Reaching here is the test (a crash ends it); both outcomes occurred.
  CHECK(refused > 0);
  CHECK(read > 0);
}

TEST_CASE("api: a shared library without the descriptor symbol is refused", "[loader][api]") {
  const fs::path file = itest::plugin_case_file("no_symbol");
  PluginRegistry reg;
  const std::string msg = message_of<PluginLoadError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  CHECK_THAT(msg, Contains("not a delaylab plugin: no 'delaylab_plugin_descriptor' symbol"));
  CHECK(reg.entries().empty());
}

TEST_CASE("api: a descriptor symbol that returns no delaylab descriptor (wrong magic) is refused", "[loader][api]") {
  const fs::path file = itest::plugin_case_file("bad_magic");
  PluginRegistry reg;
  const std::string msg = message_of<PluginLoadError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  CHECK_THAT(msg, Contains("does not return a delaylab plugin descriptor"));
}

TEST_CASE("api: a plugin built for another ABI version throws AbiMismatchError before anything else is read",
          "[loader][api]") {
  const fs::path file = itest::plugin_case_file("bad_abi");
  PluginRegistry reg;
  // The test plugin's descriptor has null kind, name, parameters and factory:
  // reading any of them first would crash or give another message.
  const std::string msg = message_of<AbiMismatchError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  CHECK_THAT(msg, Contains("built for plugin ABI version " + std::to_string(plugin_abi_version + 1)));
  CHECK_THAT(msg, Contains("needs version " + std::to_string(plugin_abi_version)));
  CHECK(reg.entries().empty());
}

TEST_CASE("api: a plugin with another build fingerprint throws AbiMismatchError naming both fingerprints",
          "[loader][api]") {
  const fs::path file = itest::plugin_case_file("bad_fingerprint");
  PluginRegistry reg;
  const std::string msg = message_of<AbiMismatchError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  CHECK_THAT(msg, Contains("build fingerprint mismatch"));
  CHECK_THAT(msg, Contains("othercc-1.0;otherlib-1;cplusplus-201703L;eigen-3.3.0;ptr4"));
  CHECK_THAT(msg, Contains(DELAYLAB_BUILD_FINGERPRINT));
}

TEST_CASE("api: a descriptor of another size throws AbiMismatchError that says the size differs",
          "[loader][api]") {
  const fs::path file = itest::plugin_case_file("bad_descriptor_size");
  PluginRegistry reg;
  const std::string msg = message_of<AbiMismatchError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  // The fingerprints match, so a message that only prints both fingerprints
  // tells the user nothing: it must name the size and the two values.
  CHECK_THAT(msg, Contains("size"));
  CHECK_THAT(msg, Contains(std::to_string(sizeof(PluginDescriptor) + 24)));
  CHECK_THAT(msg, Contains(std::to_string(sizeof(PluginDescriptor))));
}

TEST_CASE("api: two plugins of one name are refused, naming both files, in either order", "[loader][api]") {
  const fs::path dup = itest::plugin_case_file("duplicate_name");
  const fs::path builtin = itest::builtin_plugin_dir() / "delaylab_smith.so";
  REQUIRE(fs::exists(builtin));
  for (const bool builtin_first : {true, false}) {
    INFO("built-in folder first: " << builtin_first);
    const std::vector<fs::path> path = builtin_first ? std::vector<fs::path>{itest::builtin_plugin_dir(), dup.parent_path()}
                                                     : std::vector<fs::path>{dup.parent_path(), itest::builtin_plugin_dir()};
    std::string msg;
    try {
      PluginRegistry::discover(path);
      FAIL("discover() accepted two plugins named smith");
    } catch (const AbiMismatchError& e) {
      FAIL("a name clash is not an ABI mismatch: " << e.what());
    } catch (const PluginLoadError& e) {
      msg = e.what();
    }
    CHECK_THAT(msg, Contains("two plugins are named 'smith'"));
    CHECK_THAT(msg, Contains(builtin.string()));
    CHECK_THAT(msg, Contains(dup.string()));
  }
}

TEST_CASE("api: an exception from a plugin's parameters() becomes a PluginLoadError naming the file",
          "[loader][api]") {
  const fs::path file = itest::plugin_case_file("throwing_parameters");
  PluginRegistry reg;
  const std::string msg = message_of<PluginLoadError>([&] { reg.load_file(file); });
  CHECK_THAT(msg, StartsWith(file.string() + ": "));
  CHECK_THAT(msg, Contains("parameters() threw: itest: parameters() refuses to declare anything"));
  CHECK(reg.entries().empty());
}

TEST_CASE("api: a refused library leaves the registry as it was", "[loader][api]") {
  PluginRegistry reg = PluginRegistry::discover({itest::builtin_plugin_dir()});
  const std::size_t before = reg.entries().size();
  REQUIRE(before > 0);
  for (const char* c : {"garbage", "no_symbol", "bad_magic", "bad_abi", "bad_fingerprint", "bad_descriptor_size",
                        "duplicate_name", "throwing_parameters", "constructor_marker"}) {
    INFO("test plugin " << c);
    CHECK_THROWS_AS(reg.load_file(itest::plugin_case_file(c)), PluginLoadError);
    CHECK(reg.entries().size() == before);
  }
  const PluginEntry& smith = reg.find(PluginKind::predictor, "smith");
  CHECK(same_file(smith.file, itest::builtin_plugin_dir() / "delaylab_smith.so"));
  CHECK(smith.version != "9.9.9");  // not the duplicate's
}

TEST_CASE("api: one library reached twice (same folder twice, a symlink) is loaded once", "[loader][api]") {
  const fs::path dir = itest::fresh_dir("api_symlink");
  fs::create_symlink(itest::builtin_plugin_dir() / "delaylab_smith.so", dir / "delaylab_smith_link.so");
  const PluginRegistry reg =
      PluginRegistry::discover({itest::builtin_plugin_dir(), itest::builtin_plugin_dir(), dir,
                                itest::builtin_plugin_dir() / "delaylab_pid.so"});
  const PluginRegistry plain = PluginRegistry::discover({itest::builtin_plugin_dir()});
  CHECK(reg.entries().size() == plain.entries().size());
}

TEST_CASE("api: a folder that does not exist contributes nothing, a path may name one library", "[loader][api]") {
  const fs::path missing = itest::fresh_dir("api_missing") / "no_such_folder";
  const PluginRegistry none = PluginRegistry::discover({missing});
  CHECK(none.entries().empty());
  REQUIRE(none.warnings().size() == 1);
  CHECK_THAT(none.warnings().front(), StartsWith(missing.string() + ": no such plugin folder or library"));
  const PluginRegistry one = PluginRegistry::discover({missing, itest::builtin_plugin_dir() / "delaylab_pid.so"});
  REQUIRE(one.entries().size() == 1);
  CHECK(one.entries().front()->name == "pid");
  CHECK(one.entries().front()->kind == PluginKind::controller);
}

TEST_CASE("api: an unknown name lists the plugins of that kind, a name of another kind says so", "[loader][api]") {
  const PluginRegistry reg = PluginRegistry::discover({itest::builtin_plugin_dir()});
  const auto predictors = names_of_kind(reg, PluginKind::predictor);
  REQUIRE(predictors.size() >= 2);
  std::string list;
  for (const auto& n : predictors) list += (list.empty() ? "" : ", ") + n;

  const std::string msg = message_of<UnknownPluginError>([&] { reg.find(PluginKind::predictor, "smtih"); });
  CHECK_THAT(msg, StartsWith("unknown predictor plugin 'smtih'; available predictor plugins: " + list +
                             "; searched " + itest::builtin_plugin_dir().string() + " (add a folder or library with "));

  const std::string other = message_of<UnknownPluginError>([&] { reg.find(PluginKind::predictor, "pid"); });
  CHECK_THAT(other, StartsWith("unknown predictor plugin 'pid' ('pid' is a controller plugin)"));
  CHECK_THAT(other, Contains("available predictor plugins: " + list));

  const PluginRegistry empty;
  CHECK_THAT(message_of<UnknownPluginError>([&] { empty.find(PluginKind::controller, "pid"); }),
             Contains("no controller plugins are on the plugin path"));
}

TEST_CASE("api: an instance keeps its library loaded after the registry is gone", "[loader][api]") {
  Instance<Disturbance> step;
  {
    const PluginRegistry reg = PluginRegistry::discover({itest::builtin_plugin_dir() / "delaylab_step.so"});
    const Params params({{"at", ParamValue(std::int64_t{5})}, {"size", ParamValue(2.5)}});
    const RandomStream rng(0);
    step = PluginRegistry::create<Disturbance>(reg.find(PluginKind::disturbance, "step"),
                                               BuildContext{params, nullptr, rng, 100});
  }
  // The registry (and its entries) are destroyed; the vtable and code of the
  // instance live in the library, which must still be loaded.
  REQUIRE(step.get() != nullptr);
  std::vector<double> xi(100);
  step->values(0, xi);
  CHECK(xi[4] == 0.0);
  CHECK(xi[5] == 2.5);
  CHECK(xi[99] == 2.5);
}

// --------------------------------------------------------------------------
// CLI: `delaylab plugins --plugin-path <one test plugin's folder>`

namespace {

// Runs `plugins --plugin-path <the case's library>` and checks the refusal;
// then `plugins --plugin-path <its folder>`, which skips it with a warning
// saying the same, once, and lists the built-ins.
void check_cli_refusal(const std::string& test_case, const std::vector<std::string>& expected) {
  const fs::path file = itest::plugin_case_file(test_case);
  {
    const auto r = itest::delaylab({"plugins", "--plugin-path", file.string()});
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, StartsWith("delaylab: error: "));
    CHECK_THAT(r.err, Contains(file.string()));
    for (const auto& e : expected) CHECK_THAT(r.err, Contains(e));
    CHECK(r.out.empty());  // no partial listing
  }
  const auto r = itest::delaylab({"plugins", "--plugin-path", file.parent_path().string()});
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.err, StartsWith("delaylab: warning: " + file.string() + ": "));
  CHECK(count_of(r.err, "\n") == 1);
  CHECK_THAT(r.err, EndsWith("; skipped\n"));
  for (const auto& e : expected) CHECK_THAT(r.err, Contains(e));
  CHECK_THAT(r.out, Contains("smith"));
}

}  // namespace

TEST_CASE("cli: plugins lists the built-ins and exits 0 (control)", "[loader][cli]") {
  const auto r = itest::delaylab({"plugins"});
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 0);
  CHECK(r.err.empty());
  for (const char* s : {"plants:", "predictors:", "controllers:", "disturbances:", "smith", "pid", "arx", "step"})
    CHECK_THAT(r.out, Contains(s));
}

TEST_CASE("cli: a file named like a library that is not one", "[loader][cli]") {
  check_cli_refusal("garbage", {itest::plugin_case_file("garbage").string() + ": not a loadable library"});
}

TEST_CASE("cli: a library without the descriptor symbol", "[loader][cli]") {
  check_cli_refusal("no_symbol", {"no 'delaylab_plugin_descriptor' symbol"});
}

TEST_CASE("cli: a descriptor with the wrong magic number", "[loader][cli]") {
  check_cli_refusal("bad_magic", {"does not return a delaylab plugin descriptor"});
}

TEST_CASE("cli: a plugin built for another ABI version", "[loader][cli]") {
  check_cli_refusal("bad_abi", {"built for plugin ABI version " + std::to_string(plugin_abi_version + 1),
                                "needs version " + std::to_string(plugin_abi_version), "rebuild the plugin"});
}

TEST_CASE("cli: a plugin with another build fingerprint", "[loader][cli]") {
  check_cli_refusal("bad_fingerprint", {"build fingerprint mismatch", "othercc-1.0", DELAYLAB_BUILD_FINGERPRINT});
}

TEST_CASE("cli: a plugin with another descriptor size", "[loader][cli]") {
  check_cli_refusal("bad_descriptor_size", {"size", std::to_string(sizeof(PluginDescriptor) + 24)});
}

TEST_CASE("cli: a second predictor named smith clashes with the built-in one, both files named, found or named",
          "[loader][cli]") {
  const fs::path file = itest::plugin_case_file("duplicate_name");
  for (const fs::path& p : {file, file.parent_path()}) {
    const auto r = itest::delaylab({"plugins", "--plugin-path", p.string()});
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, StartsWith("delaylab: error: two plugins are named 'smith'"));
    CHECK_THAT(r.err, Contains((itest::builtin_plugin_dir() / "delaylab_smith.so").string()));
    CHECK_THAT(r.err, Contains(file.string()));
    CHECK(r.out.empty());
  }
}

TEST_CASE("cli: a library that is no plugin, in a folder or named, never runs its code", "[loader][cli]") {
  const fs::path lib = itest::plugin_case_file("constructor_marker");
  const fs::path marker = marker_file("cli_marker");
  for (const fs::path& p : {lib.parent_path(), lib}) {
    const auto r = itest::delaylab({"plugins", "--plugin-path", p.string()}, {{"DELAYLAB_ITEST_MARKER", marker.string()}});
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == (p == lib ? 2 : 0));
    CHECK_THAT(r.err, Contains(lib.string() + ": not a delaylab plugin: no 'delaylab_plugin_descriptor' symbol"));
  }
  CHECK_FALSE(fs::exists(marker));
}

TEST_CASE("cli: FIFOs, symlink loops, dangling links and folders named *.so are skipped with a warning",
          "[loader][cli]") {
  // Before: a symlink loop gave "internal error" (exit 1), and a FIFO made `plugins` wait forever.
  const StrayFolder f = stray_folder("cli_stray");
  for (const char* cmd : {"plugins", "validate"}) {
    INFO("delaylab " << cmd);
    std::vector<std::string> args{cmd};
    if (std::string(cmd) == "validate") args.push_back(itest::experiment("good.toml").string());
    args.insert(args.end(), {"--plugin-path", f.dir.string()});
    const auto r = itest::delaylab(args);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 0);
    CHECK(count_of(r.err, "delaylab: warning: ") == f.bad.size());
    for (const fs::path& bad : f.bad) CHECK(count_of(r.err, "delaylab: warning: " + bad.string() + ": ") == 1);
    CHECK_THAT(r.err, !Contains("internal error"));
    CHECK_FALSE(r.out.empty());
  }
}

TEST_CASE("cli: an exception from parameters()", "[loader][cli]") {
  check_cli_refusal("throwing_parameters", {"parameters() threw: itest: parameters() refuses to declare anything"});
}

TEST_CASE("cli: DELAYLAB_PLUGIN_PATH is searched like --plugin-path, and a folder on it that does not exist is reported",
          "[loader][cli]") {
  const fs::path file = itest::plugin_case_file("bad_abi");
  {
    const auto r = itest::delaylab({"plugins"}, {{"DELAYLAB_PLUGIN_PATH", "/nonexistent/itest:" + file.string()}});
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("delaylab: error: " + file.string() + ": built for plugin ABI version"));
  }
  const auto r =
      itest::delaylab({"plugins"}, {{"DELAYLAB_PLUGIN_PATH", "/nonexistent/itest:" + file.parent_path().string()}});
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.err, Contains("delaylab: warning: /nonexistent/itest: no such plugin folder or library"));
  CHECK_THAT(r.err, Contains("delaylab: warning: " + file.string() + ": built for plugin ABI version"));
  CHECK(count_of(r.err, "delaylab: warning: ") == 2);
}

TEST_CASE("cli: the built-in folder given again, or a symlink to a built-in, is no name clash", "[loader][cli]") {
  const fs::path dir = itest::fresh_dir("cli_symlink");
  fs::create_symlink(itest::builtin_plugin_dir() / "delaylab_smith.so", dir / "delaylab_smith_link.so");
  const auto r = itest::delaylab({"plugins", "--plugin-path", itest::builtin_plugin_dir().string(), "--plugin-path",
                                  dir.string()},
                                 {{"DELAYLAB_PLUGIN_PATH", itest::builtin_plugin_dir().string()}});
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 0);
}

TEST_CASE("cli: run and validate refuse a broken plugin named on the path before writing anything", "[loader][cli]") {
  const fs::path dir = itest::fresh_dir("cli_run_broken_plugin");
  const fs::path file = itest::plugin_case_file("bad_fingerprint");
  for (const char* cmd : {"validate", "run"}) {
    INFO("delaylab " << cmd);
    std::vector<std::string> args{cmd, itest::experiment("good.toml").string(), "--plugin-path", file.string()};
    if (std::string(cmd) == "run") args.insert(args.end(), {"--out", (dir / "out").string()});
    const auto r = itest::delaylab(args, {}, dir);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains(file.string() + ": build fingerprint mismatch"));
  }
  CHECK(itest::files_under(dir).empty());
}

TEST_CASE("cli: describe of an unknown name suggests the near miss and lists what exists", "[loader][cli]") {
  const auto r = itest::delaylab({"describe", "smiht"});
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("unknown plugin 'smiht'; did you mean 'smith'?"));
  CHECK_THAT(r.err, Contains("available: "));
  CHECK_THAT(r.err, Contains("pid"));
}

TEST_CASE("cli: an unknown plugin name in an experiment lists every plugin of that kind", "[loader][cli]") {
  // The list the message must give, from an independent source: `plugins --json`.
  const auto listing = itest::delaylab({"plugins", "--json"});
  REQUIRE(listing.exit_code == 0);
  std::vector<std::string> predictors;
  for (const auto& p : nlohmann::json::parse(listing.out))
    if (p.at("kind") == "predictor") predictors.push_back(p.at("name").get<std::string>());
  std::sort(predictors.begin(), predictors.end());
  REQUIRE(predictors.size() >= 2);
  std::string list;
  for (const auto& n : predictors) list += (list.empty() ? "" : ", ") + n;

  const fs::path file = itest::bad_experiment("unknown_plugin.toml");
  const int line = itest::line_of(file, "\"smtih\"");
  for (const char* cmd : {"validate", "run"}) {
    INFO("delaylab " << cmd);
    const fs::path out = itest::fresh_dir(std::string("cli_unknown_plugin_") + cmd) / "out";
    std::vector<std::string> args{cmd, file.string()};
    if (std::string(cmd) == "run") args.insert(args.end(), {"--out", out.string()});
    const auto r = itest::delaylab(args);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains(file.string() + ":" + std::to_string(line) + ":"));
    CHECK_THAT(r.err, Contains("predictor.plugin: unknown predictor plugin 'smtih'"));
    CHECK_THAT(r.err, Contains("available predictor plugins: " + list + ";"));
    CHECK_THAT(r.err, Contains("did you mean 'smith'?"));
    CHECK(itest::files_under(out).empty());
  }
}

TEST_CASE("api: a plugin whose declarations are wrong is refused at load, naming it and the declaration",
          "[loader][api]") {
  const std::vector<std::pair<int, std::string>> defects{
      {1, "predictor '': the plugin's name is empty"},
      {2, "predictor '../evil': the plugin's name '../evil' is path-like"},
      {3, "predictor 'bad_declarations': parameter 'alpha': its default 5.0 does not fit its own declaration"},
      {4, "predictor 'bad_declarations': parameter 'mode': its default \"fast\" does not fit its own declaration"},
      {5, "predictor 'bad_declarations': parameter 'n': its default \"three\" does not fit its own declaration"},
      {6, "predictor 'bad_declarations': a parameter has an empty name"},
      {7, "predictor 'bad_declarations': parameter 'gain' is declared twice"},
      {8, "predictor 'bad_declarations': parameter 'a.b': a name with a dot"},
      {9, "predictor 'bad_declarations': parameter 'plugin': 'plugin' is the key that names the plugin"}};
  for (const auto& [defect, says] : defects) {
    const fs::path file = itest::plugin_case_file("bad_declaration_" + std::to_string(defect));
    INFO("defect " << defect);
    PluginRegistry reg;
    const std::string msg = message_of<PluginLoadError>([&] { reg.load_file(file); });
    CHECK_THAT(msg, StartsWith(file.string() + ": " + says));
    CHECK_THAT(msg, EndsWith("; fix the plugin's declarations and rebuild it"));
    CHECK(reg.entries().empty());
    // named on the command line, it stops the command (exit 2) with that message
    const auto r = itest::delaylab({"plugins", "--plugin-path", file.string()});
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains(says));
  }
}

TEST_CASE("cli: a predictor whose extra signals are named like the trace's columns or each other is refused, exit 2",
          "[loader][cli]") {
  for (const auto& [defect, name] : std::vector<std::pair<int, std::string>>{{10, "y"}, {11, "first"}, {12, ""}}) {
    INFO("defect " << defect);
    const fs::path dir = itest::fresh_dir("extra_signals_" + std::to_string(defect));
    std::string text = itest::read_text(itest::experiment("good.toml"));
    text.replace(text.find("plugin = \"smith\"\nalpha = 1.0"), 28, "plugin = \"bad_declarations\"");
    std::ofstream(dir / "x.toml") << text;
    const auto r = itest::delaylab({"validate", (dir / "x.toml").string(), "--plugin-path",
                                    itest::plugin_case_file("bad_declaration_" + std::to_string(defect)).string()});
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("predictor 'bad_declarations': its extra signal '" + name + "'"));
    CHECK_THAT(r.err, Contains("; the plugin must rename it"));
  }
}

TEST_CASE("api: a plugin folder or library that anyone can write to, or another user owns, is not loaded, by name",
          "[loader][api]") {
  const fs::path dir = itest::fresh_dir("unsafe_plugin_folder");
  const fs::path lib = dir / "delaylab_smoothed.so";
  fs::copy_file(itest::plugin_case_file("smoothed"), lib);
  const auto names_smoothed = [](const PluginRegistry& r) { return r.find_any("smoothed") != nullptr; };
  REQUIRE(names_smoothed(PluginRegistry::discover({dir})));  // as it is: the user's own, mode 0755

  fs::permissions(dir, fs::perms::all);  // 0777, no sticky bit
  PluginRegistry open_folder = PluginRegistry::discover({dir});
  CHECK_FALSE(names_smoothed(open_folder));
  REQUIRE(open_folder.warnings().size() == 1);
  CHECK_THAT(open_folder.warnings()[0], Contains("the plugin folder " + dir.string() + " can be written by anyone (mode 0777)"));
  CHECK_THAT(message_of<PluginLoadError>([&] { PluginRegistry::discover({lib}); }), Contains("can be written by anyone"));
  const auto r = itest::delaylab({"plugins", "--plugin-path", lib.string()});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains(dir.string() + " can be written by anyone"));

  fs::permissions(dir, fs::perms::all | fs::perms::sticky_bit);  // as /tmp: each user's files are their own
  CHECK(names_smoothed(PluginRegistry::discover({dir})));
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                           fs::perms::others_exec);
  fs::permissions(lib, fs::perms::owner_all | fs::perms::group_all | fs::perms::others_all);  // the library 0777
  CHECK_FALSE(names_smoothed(PluginRegistry::discover({dir})));
  fs::permissions(lib, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);

  if (::geteuid() == 0) {  // root can give the folder away
    REQUIRE(::chown(dir.c_str(), 54321, 54321) == 0);
    const PluginRegistry theirs = PluginRegistry::discover({dir});
    CHECK_FALSE(names_smoothed(theirs));
    REQUIRE(theirs.warnings().size() == 1);
    CHECK_THAT(theirs.warnings()[0], Contains("belongs to another user (uid 54321)"));
    REQUIRE(::chown(dir.c_str(), 0, 0) == 0);
  }
}
