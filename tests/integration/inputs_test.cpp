// Issue 23 §5-§6 through the CLI: the Monte Carlo check of method = "both"
// is valid whatever the dependence between cells (common random numbers), a
// claim no cell can answer is refused by validate, and no input is silently
// ignored: --set on a section a choice axis replaces, unknown keys in it,
// grid axes set from the command line, analyze on a grid, and the command
// printed after SIGTERM to finish the grid.
#include "child_process.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <fstream>
#include <regex>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

nlohmann::json summary(const fs::path& dir) { return nlohmann::json::parse(itest::read_text(dir / "summary.json")); }

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path f = dir / name;
  std::ofstream(f) << text;
  return f;
}

const std::string first_order_loop =
    "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n"
    "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n"
    "[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
    "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n[metrics]\nstart = 60\n";

// A file whose [predictor] every cell replaces with a choice of [[grid.predictor]].
std::string choice_grid(const std::string& base_predictor = "plugin = \"smith\"\n") {
  return "[experiment]\nname = \"choices\"\nsamples = 200\nreplicates = 2\n" + first_order_loop + "[predictor]\n" +
         base_predictor +
         "[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\n"
         "[[grid.predictor]]\nlabel = \"KFP\"\nplugin = \"kfp\"\nrw_over_rv = 0.01\n";
}

}  // namespace

TEST_CASE("inputs: with common random numbers the Monte Carlo check controls its family-wise error", "[inputs][exact]") {
  // A 15 × 15 tuning grid whose cells share their replicates' noise: their
  // Monte Carlo errors are correlated, so far more than 5% of the cells can
  // lie outside their own 95% interval although the realization is right.
  const fs::path root = itest::fresh_dir("inputs_crn_check");
  const fs::path file = write(
      root, "crn.toml",
      "[experiment]\nname = \"crn\"\nsamples = 400\nreplicates = 8\nmethod = \"both\"\ncommon_random_numbers = true\n" +
          first_order_loop + "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 0.01\n"
          "[grid]\n\"controller.kp\" = { linspace = [-1.6, -0.8, 15] }\n\"controller.ti\" = { linspace = [10.0, 24.0, 15] }\n");
  const auto r = itest::delaylab({"run", file.string(), "--out", (root / "out").string(), "--jobs", "2"});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(root / "out");
  const auto& ck = s.at("exact").at("check");
  INFO(ck.dump(1).substr(0, 2000));
  CHECK(ck.at("compared").get<int>() > 1000);
  CHECK(ck.at("test") == "holm");
  CHECK(ck.at("family_error").get<double>() == 0.05);
  CHECK(ck.at("flagged").get<int>() == 0);  // a correct realization
  CHECK(ck.at("cells").empty());
  CHECK(ck.at("outside_own_interval").get<int>() >= 0);
  // the summary line says what was tested and what a correct realization gives, not "about 5% by chance"
  CHECK_THAT(r.out, !Contains("by chance"));
  CHECK_THAT(r.out, Contains("Holm") && Contains("0 of " + std::to_string(ck.at("compared").get<int>())) &&
                        Contains("a correct realization flags none"));
  CHECK_THAT(itest::read_text(root / "out" / "index.html"), Contains("Holm") && !Contains("by chance"));
}

TEST_CASE("inputs: validate refuses a claim on a Monte Carlo metric of cells that are analysed, not simulated",
          "[inputs][exact]") {
  const fs::path root = itest::fresh_dir("inputs_exact_claim");
  const fs::path file = write(root, "claim.toml",
                              "[experiment]\nname = \"claim\"\nsamples = 300\nmethod = \"exact\"\n" + first_order_loop +
                                  "[predictor]\nplugin = \"smith\"\n"
                                  "[[expect]]\nname = \"small\"\nleft = { metric = \"var_e\" }\nop = \"<\"\nvalue = 1.0\n");
  const auto v = itest::delaylab({"validate", file.string()});
  INFO(v.out << v.err);
  CHECK(v.exit_code == 2);
  CHECK_THAT(v.err, Contains("claim.toml:") && Contains("expect[0].left.metric") && Contains("'var_e'") &&
                        Contains("method = \"exact\"") && Contains("'exact_var_e'"));
  // with its exact metric the claim validates and passes
  const auto ok = itest::delaylab(
      {"validate", write(root, "claim_ok.toml", std::regex_replace(itest::read_text(file), std::regex("\"var_e\""), "\"exact_var_e\"")).string()});
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
}

TEST_CASE("inputs: --set on a section a choice axis replaces is refused, naming the axis and how to set an entry",
          "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_choice_set");
  const fs::path file = write(root, "choices.toml", choice_grid());
  REQUIRE(itest::delaylab({"validate", file.string()}).exit_code == 0);
  for (const std::string set : {"predictor.rw_over_rv=0.0001", "predictor.no_such_key=1"}) {
    INFO(set);
    const auto r = itest::delaylab({"validate", file.string(), "--set", set});
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--set " + set) && Contains("[[grid.predictor]]") && Contains("SP, KFP") &&
                          Contains("grid.predictor[LABEL]."));
  }
  const auto whole = itest::delaylab({"validate", file.string(), "--set", "predictor={plugin = \"kfp\"}"});
  CHECK(whole.exit_code == 2);
  CHECK_THAT(whole.err, Contains("[[grid.predictor]]"));

  // one choice's key, by label or by index, applies to that choice's cells
  const fs::path plain = root / "plain", labelled = root / "labelled", indexed = root / "indexed";
  REQUIRE(itest::delaylab({"run", file.string(), "--out", plain.string(), "--quiet"}).exit_code == 0);
  const auto by_label = itest::delaylab({"run", file.string(), "--out", labelled.string(), "--quiet", "--set",
                                         "grid.predictor[KFP].rw_over_rv=0.0001"});
  INFO(by_label.err);
  REQUIRE(by_label.exit_code == 0);
  REQUIRE(itest::delaylab({"run", file.string(), "--out", indexed.string(), "--quiet", "--set",
                           "grid.predictor[1].rw_over_rv=0.0001"})
              .exit_code == 0);
  CHECK(itest::read_text(labelled / "cells.csv") != itest::read_text(plain / "cells.csv"));
  CHECK(itest::read_text(labelled / "cells.csv") == itest::read_text(indexed / "cells.csv"));
  // it is that choice's value: a bad one is refused, naming the --set
  const auto negative = itest::delaylab({"validate", file.string(), "--set", "grid.predictor[KFP].rw_over_rv=-1"});
  CHECK(negative.exit_code == 2);
  CHECK_THAT(negative.err, Contains("--set grid.predictor[KFP].rw_over_rv=-1") && Contains("predictor.rw_over_rv"));
  // an unknown key of one entry is refused, naming the --set
  const auto bad = itest::delaylab({"validate", file.string(), "--set", "grid.predictor[KFP].no_such_key=1"});
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("--set grid.predictor[KFP].no_such_key=1") && Contains("unknown parameter"));
  const auto no_label = itest::delaylab({"validate", file.string(), "--set", "grid.predictor[MKFP].alpha=1"});
  CHECK(no_label.exit_code == 2);
  CHECK_THAT(no_label.err, Contains("MKFP") && Contains("SP, KFP"));
}

TEST_CASE("inputs: a key of a section a choice sets `with` it, set from the command line", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_with_set");
  const fs::path file = write(root, "schemes.toml",
                              "[experiment]\nname = \"schemes\"\nsamples = 200\nmethod = \"exact\"\n" + first_order_loop +
                                  "[predictor]\nplugin = \"none\"\n"
                                  "[[grid.controller]]\nlabel = \"SP+PI\"\nplugin = \"pid\"\nkp = -1.0\nti = 14.2\n"
                                  "with = { predictor = { plugin = \"smith\", alpha = 1.0 } }\n"
                                  "[[grid.controller]]\nlabel = \"PI\"\nplugin = \"pid\"\nkp = -0.5\nti = 14.2\n");
  const fs::path plain = root / "plain", changed = root / "changed";
  REQUIRE(itest::delaylab({"run", file.string(), "--out", plain.string(), "--quiet"}).exit_code == 0);
  const auto set = itest::delaylab({"run", file.string(), "--out", changed.string(), "--quiet", "--set",
                                    "grid.controller[SP+PI].with.predictor.alpha=0.5"});
  INFO(set.err);
  REQUIRE(set.exit_code == 0);
  CHECK(itest::read_text(changed / "cells.csv") != itest::read_text(plain / "cells.csv"));
  const auto typo = itest::delaylab({"validate", file.string(), "--set", "grid.controller[SP+PI].with.predictor.alpah=0.5"});
  CHECK(typo.exit_code == 2);
  CHECK_THAT(typo.err, Contains("--set grid.controller[SP+PI].with.predictor.alpah=0.5") &&
                           Contains("did you mean 'alpha'"));
}

TEST_CASE("inputs: an entry named by a label two entries share is refused, naming their indices", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_label_twice");
  const fs::path file = write(root, "two.toml",
                              "[experiment]\nname = \"two\"\nsamples = 300\n" + first_order_loop +
                                  "[predictor]\nplugin = \"smith\"\n[[disturbance]]\nplugin = \"step\"\nat = 100\n"
                                  "size = 0.4\n[[disturbance]]\nplugin = \"step\"\nat = 200\nsize = 0.4\n");
  const auto r = itest::delaylab({"validate", file.string(), "--set", "disturbance[step].size=0.3"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("entries 0 and 1 are both \"step\"") && Contains("disturbance[0]"));
  CHECK(itest::delaylab({"validate", file.string(), "--set", "disturbance[1].size=0.3"}).exit_code == 0);
}

TEST_CASE("inputs: an unknown key in a section a choice axis replaces is refused", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_choice_base");
  const fs::path file = write(root, "choices.toml", choice_grid("plugin = \"smith\"\nbogus_key = 3\n"));
  const auto r = itest::delaylab({"validate", file.string()});
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("choices.toml:" + std::to_string(itest::line_of(file, "bogus_key")) + ":") &&
                        Contains("predictor.bogus_key") && Contains("unknown parameter"));
}

// ... while a parameter's time in seconds (ti_s for the PID's ti, in samples) is a key of its plugin there too
TEST_CASE("inputs: a time in seconds in a section a choice axis replaces is the plugin's key", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_choice_seconds");
  const std::string plant = "[plant]\nplugin = \"fopdt\"\ngain = 1.0\ntau = 10.0\ntheta = 5.0\nts = 1.0\n";
  const std::string choices = "[[grid.controller]]\nlabel = \"PI\"\nplugin = \"pid\"\nkp = 0.5\nti_s = 10.0\n"
                              "[[grid.controller]]\nlabel = \"slow\"\nplugin = \"pid\"\nkp = 0.3\nti_s = 12.0\n";
  const auto file_with = [&](const std::string& name, const std::string& key) {
    return write(root, name, "[experiment]\nname = \"s\"\nsamples = 200\n" + plant +
                                 "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = 0.5\n" + key +
                                 " = 10.0\n" + choices);
  };
  const auto ok = itest::delaylab({"validate", file_with("seconds.toml", "ti_s").string()});
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
  const fs::path typo = file_with("typo.toml", "tix_s");
  const auto bad = itest::delaylab({"validate", typo.string()});
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("typo.toml:" + std::to_string(itest::line_of(typo, "tix_s")) + ":") &&
                          Contains("controller.tix_s"));
}

// A cell that cannot be built is named by its coordinates: the message's key may be the base section's
TEST_CASE("inputs: a grid cell whose plugins cannot be built is named by its coordinates", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_cell_named");
  const fs::path file = write(root, "g.toml", itest::read_text(itest::source_dir() / "../../experiments/examples/smith-pi.toml") +
                                                  "\n[grid]\n\"predictor.alpha\" = [0.5, 0.0]\n");
  const auto r = itest::delaylab({"validate", file.string()});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("alpha = 0 never updates the filter") &&
                        Contains("(in grid cell 1 of 2, {\"predictor.alpha\":0.0})"));
}

TEST_CASE("inputs: a grid axis set from the command line, its key quoted", "[inputs][grid]") {
  const fs::path root = itest::fresh_dir("inputs_grid_set");
  const fs::path file = write(root, "one.toml", "[experiment]\nname = \"one\"\nsamples = 200\nmethod = \"exact\"\n" +
                                                    first_order_loop + "[predictor]\nplugin = \"smith\"\n");
  const auto r = itest::delaylab({"run", file.string(), "--out", (root / "out").string(), "--quiet", "--set",
                                  "grid.\"model.gain_factor\"={ linspace = [0.8, 1.2, 9] }", "--set",
                                  "grid.\"controller.kp\"=[-1.0, -1.36]"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(root / "out");
  REQUIRE(s["cells"].size() == 18);
  CHECK(s["cells"][17]["axes"]["model.gain_factor"].get<double>() == 1.2);
  CHECK(s["cells"][17]["axes"]["controller.kp"].get<double>() == -1.36);
  // an unterminated quote is named
  const auto bad = itest::delaylab({"validate", file.string(), "--set", "grid.\"model.gain_factor=[1.0]"});
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("quote"));
}

TEST_CASE("inputs: analyze on a grid analyses its cells, never silently the base", "[inputs][analyze]") {
  const fs::path root = itest::fresh_dir("inputs_analyze_grid");
  const fs::path file = write(root, "grid.toml", "[experiment]\nname = \"g\"\nsamples = 200\n" + first_order_loop +
                                                     "[predictor]\nplugin = \"smith\"\n"
                                                     "[grid]\n\"controller.kp\" = [-0.5, -1.0, -1.36]\n");
  const auto table = itest::delaylab({"analyze", file.string()});
  INFO(table.out << table.err);
  REQUIRE(table.exit_code == 0);
  CHECK_THAT(table.out, Contains("3 cells") && Contains("controller.kp") && Contains("-0.5") && Contains("-1.36") &&
                            Contains("--cell N"));
  const auto json = itest::delaylab({"analyze", file.string(), "--json"});
  REQUIRE(json.exit_code == 0);
  const auto j = nlohmann::json::parse(json.out);
  REQUIRE(j["cells"].size() == 3);
  CHECK(j["cells"][2]["axes"]["controller.kp"] == -1.36);
  CHECK(j["cells"][0]["closed_loop"]["spectral_radius"] != j["cells"][2]["closed_loop"]["spectral_radius"]);
  // one cell, by index or by its coordinates: its whole analysis, as for a file of one cell
  const auto one = itest::delaylab({"analyze", file.string(), "--cell", "2", "--json"});
  INFO(one.err);
  REQUIRE(one.exit_code == 0);
  const auto o = nlohmann::json::parse(one.out);
  CHECK(o["cell"] == 2);
  CHECK(o["closed_loop"] == j["cells"][2]["closed_loop"]);
  const auto where = itest::delaylab({"analyze", file.string(), "--where", "controller.kp=-1.36", "--json"});
  INFO(where.err);
  REQUIRE(where.exit_code == 0);
  CHECK(nlohmann::json::parse(where.out)["closed_loop"] == o["closed_loop"]);
  const auto text = itest::delaylab({"analyze", file.string(), "--cell", "2"});
  CHECK_THAT(text.out, Contains("cell 2 of 3") && Contains("controller.kp = -1.36") && Contains("spectral radius"));
  // out of range, or no such coordinates: exit 2, naming what is valid
  const auto far = itest::delaylab({"analyze", file.string(), "--cell", "3"});
  CHECK(far.exit_code == 2);
  CHECK_THAT(far.err, Contains("0 … 2"));
  // a choice's sub-axis is no coordinate of the other choices' cells
  const auto choices = itest::delaylab(
      {"analyze", (itest::source_dir() / "../../experiments/examples/sp-vs-kfp-grid.toml").string()});
  INFO(choices.err);
  CHECK(choices.exit_code == 0);
  CHECK_THAT(choices.out, Contains("80 cells of 80") && Contains("—"));
  const auto none = itest::delaylab({"analyze", file.string(), "--where", "controller.kp=7"});
  CHECK(none.exit_code == 2);
  CHECK_THAT(none.err, Contains("no cell") && Contains("controller.kp"));
}

TEST_CASE("inputs: after SIGTERM the printed command finishes the grid, with the run's options", "[inputs][signals]") {
  const fs::path root = itest::fresh_dir("inputs_resume_command");
  const fs::path out = root / "out" / "x";
  itest::Child c({"run", itest::experiment("cluster_grid.toml").string(), "--out", out.string(), "--quiet", "--jobs",
                  "1", "--set", "experiment.seed=5", "--set", "experiment.description=\"two words\""},
                 root);
  const fs::path store = root / "out" / ".x.partial" / "results.sqlite";
  // at once: the whole grid takes about a second on a quiet machine, so a
  // fixed wait could see it finish first
  REQUIRE(itest::appears(store));
  c.signal(SIGTERM);
  c.wait();
  const std::string err = c.err();
  INFO(err);
  REQUIRE(c.exit_code() == 143);
  std::smatch m;
  REQUIRE(std::regex_search(err, m, std::regex("; (delaylab run .*) finishes the grid")));
  const std::string command = m[1];
  CHECK_THAT(command, Contains("--set experiment.seed=5") && Contains("'experiment.description=\"two words\"'") &&
                          Contains("--resume"));
  // without the run's --set it is another experiment: the refusal names the options the store was made with
  const auto bare = itest::delaylab({"run", itest::experiment("cluster_grid.toml").string(), "--out", out.string(), "--resume"});
  CHECK(bare.exit_code == 2);
  CHECK_THAT(bare.err, Contains("it was made by `delaylab run " + itest::experiment("cluster_grid.toml").string() +
                                " --set experiment.seed=5 --set 'experiment.description=\"two words\"'`"));
  // as printed, through a shell, with the program it names
  const auto resumed = itest::run("/bin/sh", {"-c", std::regex_replace(command, std::regex("^delaylab "),
                                                                          itest::cli_path().string() + " ")},
                                  {}, root);
  INFO(resumed.err);
  CHECK(resumed.exit_code == 0);
  CHECK_THAT(resumed.err, Contains("resuming from"));
  CHECK(fs::exists(out / "cells.csv"));
}
