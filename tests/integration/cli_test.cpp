// The command line as a person first meets it: no command, an unknown word,
// `help` and `version` as words, what --help says, the machine-readable
// plugin descriptions, the installed examples, and a --set that replaces a
// whole section.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <sstream>

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {
fs::path example(const std::string& name) { return itest::source_dir() / ".." / ".." / "experiments" / "examples" / name; }
}  // namespace

TEST_CASE("cli: delaylab alone lists the commands and exits 2", "[cli]") {
  const auto r = itest::delaylab({});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: a command is needed"));
  for (const char* c : {"run ", "validate ", "suite ", "analyze ", "plugins ", "describe ", "examples ", "help "})
    CHECK_THAT(r.err, Contains(std::string("\n  ") + c));
  CHECK_THAT(r.err, !Contains("A subcommand is required"));
  // the example named is this delaylab's own copy (share/delaylab/examples), not a path of the source tree
  const fs::path own = itest::cli_path().parent_path().parent_path() / "share" / "delaylab" / "examples" / "smith-pi.toml";
  CHECK_THAT(r.err, Contains("`delaylab run " + own.string() + "`"));
}

TEST_CASE("cli: an unknown command is named, with a near miss and the commands", "[cli]") {
  auto r = itest::delaylab({"frobnicate"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: unknown command 'frobnicate'\n"));
  CHECK_THAT(r.err, Contains("\n  run "));
  r = itest::delaylab({"rnu", "x.toml"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: unknown command 'rnu'; did you mean 'run'?"));
}

TEST_CASE("cli: help and version as words, and what --help says", "[cli]") {
  const auto help = itest::delaylab({"help"});
  CHECK(help.exit_code == 0);
  CHECK_THAT(help.out, Contains("Usage: delaylab"));
  CHECK_THAT(help.out, Contains("Exit codes: 0 ok, 1 a run failed"));
  CHECK_THAT(help.out, Contains("3 an expectation failed"));
  CHECK_THAT(help.out, Contains("DELAYLAB_PLUGIN_PATH"));
  const auto dash = itest::delaylab({"--help"});
  CHECK(dash.exit_code == 0);
  CHECK(dash.out == help.out);

  const auto run_help = itest::delaylab({"help", "run"});
  CHECK(run_help.exit_code == 0);
  CHECK_THAT(run_help.out, Contains("Usage: delaylab run"));
  CHECK_THAT(run_help.out, Contains("--set"));
  const auto no_topic = itest::delaylab({"help", "frobnicate"});
  CHECK(no_topic.exit_code == 2);
  CHECK_THAT(no_topic.err, StartsWith("delaylab: error: no command 'frobnicate'"));

  const auto version = itest::delaylab({"version"});
  CHECK(version.exit_code == 0);
  CHECK_THAT(version.out, StartsWith("delaylab "));
  CHECK_THAT(version.out, Contains("(plugin ABI "));
  CHECK(version.out == itest::delaylab({"--version"}).out);
}

TEST_CASE("cli: plugins --json and describe --json give typed defaults", "[cli]") {
  const auto all = itest::delaylab({"plugins", "--json"});
  REQUIRE(all.exit_code == 0);
  const auto list = nlohmann::json::parse(all.out);
  const auto d = itest::delaylab({"describe", "pid", "--json"});
  REQUIRE(d.exit_code == 0);
  const auto pid = nlohmann::json::parse(d.out);
  CHECK(pid.at("name") == "pid");
  CHECK(pid.at("kind") == "controller");
  bool found = false;
  for (const auto& p : list)
    if (p.at("name") == "pid") {
      found = true;
      CHECK(p == pid);
    }
  CHECK(found);
  std::map<std::string, nlohmann::json> params;
  for (const auto& p : pid.at("parameters")) params[p.at("name").get<std::string>()] = p;
  CHECK(params.at("ti").at("default").is_number_float());
  CHECK(params.at("ti").at("default").get<double>() == 0.0);
  CHECK(params.at("lookahead").at("default").is_boolean());
  CHECK(!params.at("kp").contains("default"));
  CHECK(params.at("kp").at("required") == true);
  CHECK(params.at("kp").at("written") == "K_p");
  // JSON has no infinity: the open limits as TOML writes them
  CHECK(params.at("u_max").at("default") == "inf");
  for (const auto& p : list)
    if (p.at("name") == "step") {
      for (const auto& q : p.at("parameters"))
        if (q.at("name") == "at") CHECK(q.at("default").is_number_integer());
    }
}

TEST_CASE("cli: describe --all --markdown is the plugin reference, with no path of this machine", "[cli]") {
  const auto r = itest::delaylab({"describe", "--all", "--markdown"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, StartsWith("# Plugin reference\n"));
  for (const char* p : {"### arx ", "### smith ", "### kfp ", "### mkfp ", "### pid ", "### step "}) CHECK_THAT(r.out, Contains(p));
  CHECK_THAT(r.out, Contains("| `rw_over_rv` | Rw/Rv |"));
  CHECK_THAT(r.out, !Contains(itest::builtin_plugin_dir().string()));
  CHECK(itest::delaylab({"describe"}).exit_code == 2);
  CHECK(itest::delaylab({"describe", "pid", "--all"}).exit_code == 2);
}

TEST_CASE("cli: delaylab examples lists the examples beside the program, one line each", "[cli]") {
  const auto r = itest::delaylab({"examples"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("share/delaylab/examples"));
  CHECK_THAT(r.out, Contains("\n  smith-pi "));
  CHECK_THAT(r.out, Contains("  The paper's first-order plant under the Smith predictor + PI (Fig. 7"));
  CHECK_THAT(r.out, Contains("\n  kfp-pi "));
  CHECK_THAT(r.out, Contains("Run one: delaylab run "));
}

TEST_CASE("cli: --set section={…} replaces the whole section, so plugins switch", "[cli][set]") {
  const fs::path work = itest::fresh_dir("set_section");
  const std::string file = example("smith-pi.toml").string();
  // the key the file gives the Smith predictor is unknown to the KFP: the message says how to switch
  const auto refused = itest::delaylab({"validate", file, "--set", "predictor.plugin=kfp"}, {}, work);
  CHECK(refused.exit_code == 2);
  CHECK_THAT(refused.err, Contains("predictor.alpha: unknown parameter of predictor 'kfp'"));
  CHECK_THAT(refused.err, Contains("replace the whole section: --set 'predictor={plugin = \"kfp\", …}'"));

  const fs::path out = work / "out";
  const auto r = itest::delaylab({"run", file, "--set", "predictor={plugin = \"kfp\", rw_over_rv = 0.02}", "--out",
                                  out.string(), "-q"},
                                 {}, work);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(itest::read_text(out / "summary.json"));
  const auto& p = s.at("experiment").at("predictor");
  CHECK(p.at("plugin") == "kfp");
  CHECK(p.at("params").at("rw_over_rv").get<double>() == 0.02);
  CHECK(!p.at("params").contains("alpha"));

  // a later --set applies inside the new section; a mistake in it names the --set
  const auto later = itest::delaylab({"validate", file, "--set", "predictor={plugin = \"kfp\"}", "--set",
                                      "predictor.rw_over_rv=-1"},
                                     {}, work);
  CHECK(later.exit_code == 2);
  CHECK_THAT(later.err, StartsWith("delaylab: error: --set predictor.rw_over_rv=-1: predictor.rw_over_rv: "));
  const auto inner = itest::delaylab({"validate", file, "--set", "predictor={plugin = \"kfp\", alpha = 0.5}"}, {}, work);
  CHECK(inner.exit_code == 2);
  CHECK_THAT(inner.err, StartsWith("delaylab: error: --set predictor={plugin = \"kfp\", alpha = 0.5}: predictor.alpha: "
                                   "unknown parameter of predictor 'kfp'"));
  // [[disturbance]] entries are replaced one at a time
  const auto whole = itest::delaylab({"validate", file, "--set", "disturbance={plugin = \"ramp\"}"}, {}, work);
  CHECK(whole.exit_code == 2);
  CHECK_THAT(whole.err, Contains("replace one of them, e.g. disturbance[0]={…}"));
  const auto one = itest::delaylab({"validate", file, "--set", "disturbance[0]={plugin = \"ramp\", slope = 0.001}"}, {}, work);
  INFO(one.err);
  CHECK(one.exit_code == 0);
}

TEST_CASE("cli: the plugin guide's worked example loads, runs, and its realization agrees with its runs", "[cli][docs]") {
  const fs::path dir = itest::plugin_case_dir("smoothed");
  const fs::path example_dir = itest::source_dir() / ".." / ".." / "docs" / "examples" / "smoothed";
  const auto d = itest::delaylab({"describe", "smoothed", "--plugin-path", dir.string()});
  INFO(d.err);
  REQUIRE(d.exit_code == 0);
  CHECK_THAT(d.out, Contains("lambda [λ] (number) = 0.5"));

  const fs::path work = itest::fresh_dir("guide_example");
  const fs::path out = work / "out";
  const auto r = itest::delaylab(
      {"run", (example_dir / "smoothed.toml").string(), "--plugin-path", dir.string(), "--out", out.string(), "-q"}, {}, work);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(itest::read_text(out / "summary.json"));
  const auto& exact = s.at("cells").at(0).at("exact");
  CHECK(exact.at("linear") == true);  // the host accepted the realization
  CHECK(exact.at("stable") == true);
  // a wrong realization puts the Monte Carlo means far from the exact values: Holm's test flags them
  const auto& check = s.at("exact").at("check");
  CHECK(check.at("compared").get<int>() >= 5);
  CHECK(check.at("flagged").get<int>() == 0);
  // the extra signal is recorded, and drawn under its label
  CHECK_THAT(itest::read_text(out / "trace.csv"), StartsWith("t,y,y_true,y_sp,u,xi,yhat,y_s\n"));
  CHECK(fs::is_regular_file(out / "response.png"));
}

// issue 24 §6: any bytes in, a clear answer out. A name that is not UTF-8 (a
// file's, a plugin folder's) is the user's and runs, shown in JSON with its
// odd bytes as \xNN; a --set is text, one value, and is refused otherwise.
TEST_CASE("cli: names that are not UTF-8 run, and their JSON is valid", "[cli][bytes]") {
  const fs::path work = itest::fresh_dir("bytes_names");
  const fs::path file = work / "exp\xfe.toml";
  fs::copy_file(itest::experiment("good.toml"), file);
  const auto r = itest::delaylab({"run", file.string(), "--out", (work / "a").string(), "-q"}, {}, work);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(itest::read_text(work / "a" / "summary.json"));
  CHECK(s.at("experiment_file") == (work / "exp\\xFE.toml").string());
  // ... but not as the experiment's name (and output folder), which is text
  std::string text = itest::read_text(file);
  text.erase(text.find("name = \"itest-good\""), std::string("name = \"itest-good\"").size());
  std::ofstream(work / "noname\xfe.toml", std::ios::binary) << text;
  const auto n = itest::delaylab({"run", (work / "noname\xfe.toml").string(), "-q"}, {}, work);
  CHECK(n.exit_code == 2);
  CHECK_THAT(n.err, Contains("experiment.name: (the file's name") && Contains("is not UTF-8 text"));
  CHECK_FALSE(fs::exists(work / "out"));

  // a plugin folder of such a name: run, summary.json and plugins --json
  const fs::path plugins = work / "plug\xff";
  fs::create_directories(plugins);
  fs::copy_file(itest::plugin_case_file("smoothed"), plugins / itest::plugin_case_file("smoothed").filename());
  const fs::path example = itest::source_dir() / ".." / ".." / "docs" / "examples" / "smoothed" / "smoothed.toml";
  const auto p = itest::delaylab({"run", example.string(), "--plugin-path", plugins.string(), "--out",
                                  (work / "b").string(), "-q"}, {}, work);
  INFO(p.err);
  REQUIRE(p.exit_code == 0);
  const auto sp = nlohmann::json::parse(itest::read_text(work / "b" / "summary.json"));
  bool shown = false;
  for (const auto& plugin : sp.at("plugins")) shown |= plugin.at("file").get<std::string>().find("plug\\xFF/") != std::string::npos;
  CHECK(shown);
  const auto list = itest::delaylab({"plugins", "--json", "--plugin-path", plugins.string()}, {}, work);
  REQUIRE(list.exit_code == 0);
  CHECK_THAT(nlohmann::json::parse(list.out).dump(), Contains("plug\\\\xFF/"));
}

TEST_CASE("cli: a --set that is not one value of text is refused before anything runs", "[cli][bytes][set]") {
  const fs::path work = itest::fresh_dir("bytes_set");
  const std::string good = itest::experiment("good.toml").string();
  const std::string out = (work / "out").string();
  for (const std::string& set : {std::string("experiment.description=caf\xe9"), std::string("plant.delay\xff=3")}) {
    const auto r = itest::delaylab({"run", good, "--out", out, "-q", "--set", set}, {}, work);
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, StartsWith("delaylab: error: --set ") && Contains("\\x") && Contains("not UTF-8 text"));
    const auto v = itest::delaylab({"validate", good, "--set", set}, {}, work);
    CHECK(v.exit_code == 2);
  }
  // content after the value: TOML would read a second key, which the override dropped
  for (const std::string& set : {std::string("controller.kp=-0.5\nti = 3.0"), std::string("controller.kp=-0.5\n[x]\ny=1"),
                                 std::string("experiment.description=a\nb")}) {
    const auto r = itest::delaylab({"run", good, "--out", out, "-q", "--set", set}, {}, work);
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--set \"" + set.substr(0, set.find('\n')) + "\\n") &&
                          Contains("the value has content after it"));
  }
  CHECK(itest::files_under(work).empty());
  // a value and a comment, or a trailing line break, is one value
  const auto ok = itest::delaylab({"run", good, "--out", out, "-q", "--set", "controller.kp=-0.5 # tuned\n"}, {}, work);
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
}

TEST_CASE("cli: a suite file whose outputs would collide with the suite's own files is refused before running", "[cli][suite]") {
  const fs::path work = itest::fresh_dir("suite_collision");
  fs::create_directories(work / "suite");
  fs::copy_file(itest::experiment("good.toml"), work / "suite" / "a.toml");
  fs::copy_file(itest::experiment("good.toml"), work / "suite" / "index.html.toml");
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = itest::delaylab({"suite", (work / "suite").string(), "--out", (work / "out").string(), "-q"}, {}, work);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains((work / "suite" / "index.html.toml").string() + ": its outputs would go to the folder "
                             "'index.html'") && Contains("nothing was run"));
  CHECK_FALSE(fs::exists(work / "out"));
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10));
  // a file name that is not UTF-8 would be the name of its output folder
  fs::remove(work / "suite" / "index.html.toml");
  fs::copy_file(itest::experiment("good.toml"), work / "suite" / "b\xff.toml");
  const auto bytes = itest::delaylab({"suite", (work / "suite").string(), "--out", (work / "out").string(), "-q"}, {}, work);
  CHECK(bytes.exit_code == 2);
  CHECK_THAT(bytes.err, Contains("is not UTF-8 text") && Contains("nothing was run"));
  CHECK_FALSE(fs::exists(work / "out"));
}

TEST_CASE("cli: a mistyped option is named with the command's nearest option, as a mistyped command is", "[cli]") {
  auto r = itest::delaylab({"run", example("smith-pi.toml").string(), "--ot", "out/x"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: `run` has no option '--ot'; did you mean '--out'?\n"));
  CHECK_THAT(r.err, Contains("`delaylab help run`"));
  CHECK_THAT(r.err, !Contains("were not expected"));
  r = itest::delaylab({"suite", "experiments", "--quite"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: `suite` has no option '--quite'; did you mean '--quiet'?"));
  r = itest::delaylab({"validate", example("smith-pi.toml").string(), "--reduce=1"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("`validate` has no option '--reduce'; did you mean '--reduced'?"));
  // nothing near, or a one-letter option (one edit from every other): CLI11's own message stays
  for (const char* word : {"--frobnicate", "-x"}) {
    r = itest::delaylab({"run", example("smith-pi.toml").string(), word});
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains(word) && !Contains("did you mean"));
  }
}

TEST_CASE("cli: --jobs 0 has a stated meaning: one a core, as without --jobs", "[cli]") {
  for (const char* cmd : {"run", "suite", "merge"}) {
    const auto r = itest::delaylab({"help", cmd});
    INFO(cmd << ": " << r.out);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("0 or none given: one a core"));
  }
}

TEST_CASE("cli: a near miss that swaps two letters is suggested before one that adds two", "[cli]") {
  const auto r = itest::delaylab({"describe", "pdi"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("unknown plugin 'pdi'; did you mean 'pid'?"));
}

TEST_CASE("cli: an unknown plugin's error names the folders searched and how to add one", "[cli][loader]") {
  const fs::path extra = itest::fresh_dir("cli_unknown_plugin_path");
  const fs::path env_dir = itest::fresh_dir("cli_unknown_plugin_env");
  const itest::EnvChanges env{{"DELAYLAB_PLUGIN_PATH", env_dir.string()}};
  const auto d = itest::delaylab({"describe", "smiht", "--plugin-path", extra.string()}, env);
  INFO("stderr: " << d.err);
  CHECK(d.exit_code == 2);
  const fs::path file = itest::bad_experiment("unknown_plugin.toml");
  const auto v = itest::delaylab({"validate", file.string(), "--plugin-path", extra.string()}, env);
  INFO("stderr: " << v.err);
  CHECK(v.exit_code == 2);
  for (const std::string& err : {d.err, v.err}) {
    CHECK_THAT(err, Contains("; searched "));
    CHECK_THAT(err, Contains(env_dir.string() + ", " + extra.string()));
    CHECK_THAT(err, Contains("DELAYLAB_PLUGIN_PATH=DIR"));
    CHECK_THAT(err, Contains("--plugin-path DIR"));
  }
}

TEST_CASE("cli: examples gives each example's first sentence whole, however many comment lines it spans", "[cli]") {
  const auto r = itest::delaylab({"examples"});
  REQUIRE(r.exit_code == 0);
  // sentences that run over two to four comment lines of their files
  CHECK_THAT(r.out, Contains("under PI alone, the Smith predictor and the KFP, when the model's dead time is wrong by "
                             "−30 % … +30 %: the classical weak point of dead-time compensation.\n"));
  CHECK_THAT(r.out, Contains("under the Smith predictor and the filtered Smith predictor of Normey-Rico and Camacho.\n"));
  // "(Fig. 7, …)" does not end the sentence; the second comment line (the plant's equation) is not shown
  CHECK_THAT(r.out, Contains("  The paper's first-order plant under the Smith predictor + PI (Fig. 7, with noise and a load "
                             "step).\n"));
  CHECK_THAT(r.out, !Contains("0.9321"));
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line) && !line.empty();)
    if (line.rfind("  ", 0) == 0) CHECK_THAT(line, Catch::Matchers::EndsWith("."));
}

// issue 28 §5: on an experiment analysed exactly (fig17: unstable cells,
// stability boundaries, no run simulated), the messages say whose they are,
// the progress agrees with the count of runs, and suite prints the boundaries.
TEST_CASE("cli: run's notes name their experiment, and its progress counts the runs it simulates", "[cli][exact]") {
  const fs::path file = itest::source_dir() / ".." / ".." / "experiments" / "walgama1989" / "fig17-stability-boundary.toml";
  const fs::path out = itest::fresh_dir("cli_notes_named") / "out";
  const auto r = itest::delaylab({"run", file.string(), "--out", out.string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Contains("delaylab: fig17-stability-boundary: ") && Contains(" cell(s) are unstable"));
  CHECK_THAT(r.err, !Contains("delaylab: 1") && !Contains("delaylab: 2") && !Contains("delaylab: 3"));
  CHECK_THAT(r.out, Contains("fig17-stability-boundary: 0 run(s) in "));
  CHECK_THAT(r.err, !Contains("runs done"));  // no "264/264 runs done" for the 0 runs simulated
  CHECK_THAT(r.out, Contains("\n  exact: stability changes along "));
  // the same notes in -q: still named
  const auto q = itest::delaylab({"run", file.string(), "--out", out.string(), "-q"});
  CHECK_THAT(q.err, Contains("delaylab: fig17-stability-boundary: ") && Contains(" cell(s) are unstable"));
}

TEST_CASE("cli: suite prints the stability boundaries that run prints, beneath their experiment", "[cli][suite][exact]") {
  const fs::path dir = itest::fresh_dir("cli_suite_boundaries");
  fs::create_directories(dir / "in");
  fs::copy_file(itest::source_dir() / ".." / ".." / "experiments" / "walgama1989" / "fig17-stability-boundary.toml",
                dir / "in" / "fig17-stability-boundary.toml");
  const auto run = itest::delaylab({"run", (dir / "in" / "fig17-stability-boundary.toml").string(), "--out",
                                    (dir / "run").string()});
  REQUIRE(run.exit_code == 0);
  std::vector<std::string> boundaries;
  std::istringstream run_lines(run.out);
  for (std::string line; std::getline(run_lines, line);)
    if (line.rfind("  exact: stability changes along ", 0) == 0 || line.rfind("  exact: … ", 0) == 0)
      boundaries.push_back(line.substr(2));
  REQUIRE_FALSE(boundaries.empty());
  const auto s = itest::delaylab({"suite", (dir / "in").string(), "--out", (dir / "suite").string()});
  INFO(s.out << s.err);
  REQUIRE(s.exit_code == 0);
  const auto at = s.out.find("  fig17-stability-boundary ");
  REQUIRE(at != std::string::npos);
  for (const auto& b : boundaries) CHECK_THAT(s.out.substr(at), Contains("\n      " + b + "\n"));
}

TEST_CASE("cli: validate on a choice grid names the plugins of its choices, not only the file's base ones", "[cli]") {
  const fs::path file = itest::source_dir() / ".." / ".." / "experiments" / "walgama1989" / "fig17-stability-boundary.toml";
  const auto r = itest::delaylab({"validate", file.string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("; plant 'arx', predictors 'mkfp', 'kfp', controllers 'incremental_predictive', "
                             "'predictive')"));
  const auto one = itest::delaylab({"validate", example("smith-pi.toml").string()});
  CHECK_THAT(one.out, Contains("predictor 'smith', controller 'pid')"));
}

TEST_CASE("cli: this delaylab's share folder has the README its docs link to and the paper's experiments", "[cli]") {
  const fs::path share = itest::cli_path().parent_path().parent_path() / "share" / "delaylab";
  // docs/*.md link ../README.md: it is there, the one of the source tree
  CHECK(itest::read_text(share / "README.md") == itest::read_text(itest::source_dir() / ".." / ".." / "README.md"));
  // every experiment of the paper, for `delaylab suite`
  std::size_t paper = 0;
  for (const auto& e : fs::directory_iterator(itest::source_dir() / ".." / ".." / "experiments" / "walgama1989")) {
    INFO(e.path().filename());
    CHECK(fs::exists(share / "walgama1989" / e.path().filename()));
    ++paper;
  }
  CHECK(paper > 10);
  const auto r = itest::delaylab({"examples"});
  CHECK_THAT(r.out, Contains("The paper's experiments, in one report: delaylab suite " + (share / "walgama1989").string() + "\n"));
  const auto v = itest::delaylab({"validate", (share / "walgama1989" / "fig17-stability-boundary.toml").string()});
  CHECK(v.exit_code == 0);
}
