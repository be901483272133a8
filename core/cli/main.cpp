// delaylab command line. Exit codes: 0 ok, 1 a run failed (diverged, non-finite,
// plugin error), 2 bad input (experiment file, parameter, plugin, output
// folder), 3 an expectation failed, 4 tune found no setting that meets the
// constraints, 130 / 143 stopped by SIGINT / SIGTERM.
#include "commands.hpp"
#include "config.hpp"
#include "interrupt.hpp"
#include "options.hpp"
#include "output_generation.hpp"
#include "sizes.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <unistd.h>

namespace {

// What --help ends with: what a script and a shell need to know.
constexpr const char* help_footer =
    "Exit codes: 0 ok, 1 a run failed (diverged, non-finite value, plugin error), 2 bad input (experiment file,\n"
    "--set, plugin, parameter, output folder), 3 an expectation failed, 4 tune: no setting meets the constraints,\n"
    "130 / 143 stopped by SIGINT / SIGTERM.\n"
    "Plugins are searched in this delaylab's own plugin folder, then in DELAYLAB_PLUGIN_PATH (folders or\n"
    "libraries, ':'-separated), then in each --plugin-path. `delaylab help COMMAND` shows a command's options.";

// The subcommands, one line each, for `delaylab` alone and an unknown word.
std::string subcommand_list(const CLI::App& app) {
  std::string s = "commands:\n";
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    std::string name = sub->get_name();
    name.resize(std::max<std::size_t>(name.size(), 10), ' ');
    s += "  " + name + "  " + sub->get_description() + "\n";
  }
  return s;
}

const CLI::App* find_subcommand(const CLI::App& app, const std::string& name) {
  const auto found = app.get_subcommands([&](const CLI::App* sub) { return sub->get_name() == name; });
  return found.empty() ? nullptr : found.front();
}

// `mpirun -n N delaylab run EXP` would start N processes that each run the
// whole grid into one folder: under mpirun with more than one rank, `run` is
// handed to delaylab-mpi beside this binary (docs/cluster.md), which spreads
// the grid over the ranks; without it, the run is refused.
void hand_run_to_mpi(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) != "run") return;
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (!size) size = std::getenv("PMI_SIZE");
  if (!size || std::atol(size) <= 1) return;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path mpi = self.parent_path() / "delaylab-mpi";
  if (!ec && ::access(mpi.c_str(), X_OK) == 0) {
    ::execv(mpi.c_str(), argv);  // returns only if it failed
  }
  std::cerr << "delaylab: error: started by mpirun with " << size
            << " ranks, and each would run the whole grid: run it with delaylab-mpi (built where CMake finds MPI"
            << (ec ? "" : "; not found beside " + self.string()) << "), or without mpirun\n";
  std::exit(2);
}

// For an option the command does not have (`run x.toml --ot out/x`), the
// first such word with the command's nearest option, as for a mistyped
// command; empty when no word is near one (CLI11's own message is kept).
std::string nearest_option(const CLI::App& app, int argc, char** argv) {
  const CLI::App* command = argc > 1 ? find_subcommand(app, argv[1]) : nullptr;
  if (command == nullptr) return {};
  // long options only: every one-letter option is one edit from any other
  std::vector<std::string> names;
  for (const CLI::Option* opt : command->get_options())
    for (const std::string& n : opt->get_lnames()) names.push_back("--" + n);
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") break;
    if (arg.size() < 3 || arg.rfind("--", 0) != 0) continue;
    const std::string word = arg.substr(0, arg.find('='));
    if (std::find(names.begin(), names.end(), word) != names.end()) continue;
    const std::string near = delaylab::did_you_mean(word, names);
    if (near.empty()) continue;
    return "`" + std::string(argv[1]) + "` has no option '" + word + "'; did you mean '" + near + "'?";
  }
  return {};
}

// A finished command's exit status, and the process's end: its outputs are
// written and closed (a generation is committed before its command
// returns), so nothing is left to do but give back memory and unload the
// libraries, which the kernel does at once for a process that ends. Ending
// here skips the static destructors and unloading the report library and
// OpenCV (for W1, under 1 ms of the 3–4 the process took after its last
// file); stdout and stderr are flushed first. Sanitizer builds end normally:
// their leak check runs at exit.
int finished(int code) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return code;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
  return code;
#endif
#endif
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  std::_Exit(code);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace delaylab::cli;
  hand_run_to_mpi(argc, argv);
  // named, so that the usage line says `delaylab`, not the path it was started by
  CLI::App app{"delaylab: simulate, compare and report on feedback control of processes with noise and time delays",
               "delaylab"};
  app.set_version_flag("--version", std::string("delaylab ") + delaylab::version_string + " (plugin ABI " +
                                        std::to_string(delaylab::plugin_abi_version) + ")");
  app.require_subcommand(1);
  app.footer(help_footer);

  CommonOptions common;
  auto add_common = [&](CLI::App* sub) { add_plugin_path_option(*sub, common); };

  RunOptions run;
  auto* run_cmd = add_run_command(app, "run an experiment (grid): DIR/summary.json, cells.csv, trace(s), plots, index.html",
                                  "parallel runs (0 or none given: one a core)", run, common);

  RunOptions merge;
  std::filesystem::path merge_out;
  std::vector<std::filesystem::path> merge_stores;
  auto* merge_cmd = app.add_subcommand(
      "merge", "combine the result stores of a grid's shards (run --shard K/N) into the grid's outputs");
  merge_cmd->add_option("out", merge_out, "output folder, e.g. out/NAME")->required();
  merge_cmd->add_option("stores", merge_stores, "the shards' results.sqlite files")->required();
  merge_cmd->add_option("--jobs,-j", merge.jobs, "threads for the exact analysis (0 or none given: one a core)")
      ->check(whole_number(0, delaylab::max_jobs));
  merge_cmd->add_flag("--quiet,-q", merge.quiet, "no progress output");
  add_common(merge_cmd);

  DiffOptions diff;
  auto* diff_cmd = app.add_subcommand(
      "diff", "what changed between two runs of one experiment (or two suites): cells, claims, figures; exit 0/1/3");
  diff_cmd->add_option("baseline", diff.baseline, "the baseline: a run's or a suite's output folder, or a results.sqlite")
      ->required();
  diff_cmd->add_option("new", diff.now, "the run to compare with it, of the same kind")->required();
  diff_cmd->add_option("--out", diff.out, "report folder (default: out/diff-<experiment or suite name>)");
  diff_cmd->add_option("--tolerance", diff.tolerances,
                       "METRIC=P%: a significant change of METRIC beyond P% of the baseline exits 3 (repeatable)");
  diff_cmd->add_option("--exact-tolerance", diff.exact_tolerance,
                       "relative change of an exact metric that counts as a change (default 1e-9)");
  diff_cmd->add_flag("--allow-different", diff.allow_different,
                     "compare runs of different experiments (another plant, other axes), listing what differs");
  diff_cmd->add_flag("--quiet,-q", diff.quiet, "print nothing but errors");
  diff_cmd->footer(
      "Exit codes of diff: 0 no significant change, 1 significant changes within the tolerances (or cells, claims,\n"
      "experiments on one side only), 2 bad input or not the same experiment, 3 a claim flipped, a tolerance is\n"
      "exceeded, or a cell became unstable or had failed runs (docs/ci.md).");
  add_common(diff_cmd);

  RunOptions validate;
  auto* validate_cmd = app.add_subcommand("validate", "check an experiment file without running it");
  validate_cmd->add_option("experiment", validate.file, "experiment file (TOML)")->required();
  validate_cmd->add_option("--set", validate.overrides, "override a parameter: path=value");
  validate_cmd->add_flag("--reduced", validate.reduced, "apply the file's [reduced] overrides");
  validate_cmd->add_option("--max-runs", validate.max_runs, "refuse grids with more runs than this, as run does")
      ->check(whole_number(1, std::numeric_limits<long>::max()));
  add_common(validate_cmd);

  bool plugins_json = false;
  auto* plugins_cmd = app.add_subcommand("plugins", "list the plugins on the plugin path");
  plugins_cmd->add_flag("--json", plugins_json, "machine-readable output");
  add_common(plugins_cmd);

  DescribeOptions describe;
  auto* describe_cmd = app.add_subcommand("describe", "print a plugin's help: summary and parameters");
  describe_cmd->add_option("name", describe.name, "plugin name");
  describe_cmd->add_flag("--all", describe.all, "every plugin on the plugin path");
  describe_cmd->add_flag("--sections", describe.sections,
                         "the declared keys of [experiment], [model] and [metrics] (with --markdown)");
  describe_cmd->add_option("--docs", describe.docs,
                           "a table the docs copy from the code, in Markdown: plugins, sections, plugin-kinds, "
                           "linearity, output-files (scripts/generate_docs.sh)");
  auto* describe_json = describe_cmd->add_flag("--json", describe.json, "machine-readable output");
  describe_cmd->add_flag("--markdown", describe.markdown, "a Markdown reference (docs/plugins.md)")->excludes(describe_json);
  add_common(describe_cmd);

  CheckPluginOptions check;
  auto* check_cmd = app.add_subcommand(
      "check-plugin", "check that a plugin library does what the engine relies on (PASS / FAIL / SKIP per check)");
  check_cmd->add_option("library", check.file, "the plugin's shared library (.so)")->required();
  check_cmd->add_option("--set", check.overrides,
                        "a parameter of the plugin: key=value; or of the context: plant.key=value, model.key=value, …");
  check_cmd->add_flag("--json", check.json, "machine-readable output");
  check_cmd->add_option("--samples", check.samples, "samples of each driven run (default 200)")
      ->check(whole_number(10, 100000));
  check_cmd->add_option("--seed", check.seed, "seed of the plugin's stream and of the random inputs (default 1)");
  add_common(check_cmd);

  auto* examples_cmd = app.add_subcommand("examples", "list the example experiments that come with delaylab");
  add_common(examples_cmd);

  RunOptions suite;
  std::filesystem::path suite_dir;
  auto* suite_cmd = app.add_subcommand(
      "suite", "run every experiment file of a folder and write one report with a front page (make demo)");
  suite_cmd->add_option("folder", suite_dir, "folder of experiment files, e.g. experiments/walgama1989")->required();
  suite_cmd->add_option("--out", suite.out, "output folder (default: out/<folder name>)");
  suite_cmd->add_option("--title", suite.title, "the front page's heading (default: the folder name)");
  suite_cmd->add_flag("--reduced", suite.reduced, "apply each file's [reduced] overrides (fewer samples, for CI)");
  suite_cmd->add_option("--jobs,-j", suite.jobs, "parallel runs (0 or none given: one a core)")
      ->check(whole_number(0, delaylab::max_jobs));
  suite_cmd->add_flag("--quiet,-q", suite.quiet, "no progress output");
  add_lanes_option(*suite_cmd, suite);
  suite_cmd->add_option("--junit", suite.junit, "also write every claim's verdict as JUnit XML to FILE (for CI)");
  add_common(suite_cmd);

  RunOptions analyze;
  bool analyze_json = false;
  auto* analyze_cmd = app.add_subcommand(
      "analyze", "innovation-model analysis of the experiment's predictor (Eqs. 14-15): G_F, poles, gains");
  analyze_cmd->add_option("experiment", analyze.file, "experiment file (TOML)")->required();
  analyze_cmd->add_option("--set", analyze.overrides, "override a parameter: path=value");
  analyze_cmd->add_flag("--json", analyze_json, "machine-readable output");
  AnalyzeSelection analyze_select;
  analyze_cmd->add_option("--cell", analyze_select.cell, "on a grid: analyse cell N in full (as numbered in cells.csv)")
      ->check(whole_number(0, std::numeric_limits<long>::max()));
  analyze_cmd->add_option("--where", analyze_select.where,
                          "on a grid: analyse the cell(s) whose coordinates match axis=value (repeatable)");
  add_common(analyze_cmd);

  RunOptions tune;
  auto* tune_cmd = app.add_subcommand(
      "tune", "the best setting of an experiment's [tune] knobs for its criterion under its constraints, per cell");
  tune_cmd->add_option("experiment", tune.file, "experiment file (TOML) with a [tune] section")->required();
  tune_cmd->add_option("--out", tune.out, "output folder (default: out/<experiment name>)");
  tune_cmd->add_option("--set", tune.overrides, "override a parameter or a [tune] key: path=value");
  tune_cmd->add_option("--jobs,-j", tune.jobs, "cells tuned in parallel (0 or none given: one a core)")
      ->check(whole_number(0, delaylab::max_jobs));
  tune_cmd->add_flag("--quiet,-q", tune.quiet, "print only what could not be met");
  tune_cmd->add_flag("--reduced", tune.reduced, "apply the file's [reduced] overrides");
  add_common(tune_cmd);

  auto* help_cmd = app.add_subcommand("help", "show this help, or a command's: delaylab help run");
  std::string help_topic;
  help_cmd->add_option("command", help_topic, "the command to explain");
  app.add_subcommand("version", "print the version and the plugin ABI");

  // A word that is no subcommand is named, with the subcommands (CLI11 alone
  // says only "A subcommand is required").
  if (argc < 2) {
    // an example of this delaylab's own (installed or build) tree: a source-tree path means nothing installed
    std::error_code ec;
    std::filesystem::path example = "experiments/examples/smith-pi.toml";
    try {
      if (std::filesystem::exists(examples_folder() / "smith-pi.toml", ec)) example = examples_folder() / "smith-pi.toml";
    } catch (const std::exception&) {
    }
    std::cerr << "delaylab: a command is needed, e.g. `delaylab run " << example.string()
              << "` (`delaylab examples` lists the others)\n\n"
              << subcommand_list(app) << "\n`delaylab --help` says more.\n";
    return exit_bad_input;
  }
  if (argv[1][0] != '-' && find_subcommand(app, argv[1]) == nullptr) {
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(sub->get_name());
    const std::string near = delaylab::did_you_mean(argv[1], names);
    std::cerr << "delaylab: error: unknown command '" << argv[1] << "'"
              << (near.empty() ? "" : "; did you mean '" + near + "'?") << "\n\n"
              << subcommand_list(app);
    return exit_bad_input;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    const std::string near = nearest_option(app, argc, argv);
    if (near.empty()) {
      app.exit(e);
    } else {
      std::cerr << "delaylab: error: " << near << "\n`delaylab help " << argv[1] << "` lists its options.\n";
    }
    return exit_bad_input;
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return exit_bad_input;
  }

  if (*help_cmd) {
    if (help_topic.empty()) {
      // app.help() would show the parsed `help` subcommand's
      std::cout << app.get_formatter()->make_help(&app, "delaylab", CLI::AppFormatMode::Normal);
      return exit_ok;
    }
    const CLI::App* sub = find_subcommand(app, help_topic);
    if (sub == nullptr || sub == help_cmd) {
      std::cerr << "delaylab: error: no command '" << help_topic << "'\n\n" << subcommand_list(app);
      return exit_bad_input;
    }
    std::cout << sub->help("delaylab");
    return exit_ok;
  }
  if (app.got_subcommand("version")) {
    std::cout << app.version() << '\n';
    return exit_ok;
  }

  // Every command below may read a relative path (a file, the default out/,
  // a plugin folder): from a deleted working folder none resolves, so stop at once.
  if (std::error_code ec; std::filesystem::current_path(ec).empty() || ec) {
    std::cerr << "delaylab: error: " << (ec.value() == ENOENT ? delaylab::working_folder_gone : "cannot read the working folder: " + ec.message())
              << '\n';
    return exit_bad_input;
  }
  // run and suite stop cleanly on SIGINT / SIGTERM; the other commands just end
  if (*run_cmd || *suite_cmd || *merge_cmd || *diff_cmd) install_interrupt_handlers();
  try {
    if (*run_cmd) return finished(command_run(run, common));
    if (*validate_cmd) return command_validate(validate, common);
    if (*plugins_cmd) return command_plugins(plugins_json, common);
    if (*describe_cmd) return command_describe(describe, common);
    if (*check_cmd) return command_check_plugin(check, common);
    if (*examples_cmd) return command_examples(common);
    if (*analyze_cmd) return command_analyze(analyze, analyze_json, analyze_select, common);
    if (*suite_cmd) return finished(command_suite(suite_dir, suite, common));
    if (*tune_cmd) return command_tune(tune, common);
    if (*merge_cmd) return finished(command_merge(merge_out, merge_stores, merge, common));
    if (*diff_cmd) return command_diff(diff, common);
  } catch (const Interrupted& e) {
    if (::isatty(2)) std::cerr << '\n';  // below the progress bar
    std::cerr << "delaylab: " << e.what() << '\n';
    return e.exit_code();
  } catch (const delaylab::Error& e) {
    std::cerr << "delaylab: error: " << e.what() << '\n';
    return exit_bad_input;
  } catch (const std::exception& e) {
    std::cerr << "delaylab: internal error: " << e.what() << '\n';
    return exit_run_failed;
  }
  return exit_ok;
}
