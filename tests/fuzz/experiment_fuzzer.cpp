// libFuzzer harness over the experiment path, up to where runs would start:
// TOML parsing, --set overrides, [reduced], the grid's size and expansion,
// resolving every cell against the build's plugins, the exact analysis,
// expectations and plot checks — delaylab::cli::check_document(), what
// `validate` and `run` do before anything runs.
//
// The input is an experiment file; a line "#set path=value" (a TOML comment)
// is also given as --set, and a line "#reduced" applies [reduced]. An input
// passes when it is accepted (and what summary.json records of it dumps as
// JSON) or refused with a delaylab::Error (a message for the user); anything else that escapes (std::out_of_range, a JSON type
// error, bad_alloc: an "internal error" of the CLI) aborts, as do the
// sanitizers' findings.
//
//   cmake --preset fuzz && cmake --build build-fuzz --target fuzz_experiment
//   build-fuzz/bin/fuzz_experiment -dict=tests/fuzz/experiment.dict tests/fuzz/corpus
//
// The same file builds tests/fuzz/replay (every build): each file of
// tests/fuzz/regressions/ run through this function, as a ctest.
#include "common.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/limits.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <string>

namespace {

const delaylab::PluginRegistry& registry() {
  static const delaylab::PluginRegistry reg = delaylab::PluginRegistry::discover({DELAYLAB_PLUGIN_DIR});
  return reg;
}

// A budget for one input, so that the fuzzer spends its time on the checks
// and not on what a valid file may legitimately ask for: a horizon of 10^7
// samples allocates 80 MB a cell, the exact analysis at d = 300 takes 19 s.
// Values beyond the limits are refused before they cost anything, and stay in.
bool over_budget(const delaylab::ExperimentDocument& doc) {
  const auto costly = [&](const char* path, std::int64_t from, std::int64_t limit) {
    const auto v = doc.integer_at(path);
    return v && *v > from && *v <= limit;
  };
  // a dead time θ in seconds is as many samples at the corpus's Ts = 1 s
  return costly("experiment.samples", 20'000, delaylab::max_samples) ||
         costly("plant.delay", 40, delaylab::max_delay) || costly("model.delay", 40, delaylab::max_delay) ||
         costly("plant.theta", 40, delaylab::max_delay) || costly("model.theta", 40, delaylab::max_delay);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  delaylab::cli::RunOptions opt;
  opt.file = "fuzz.toml";
  opt.max_runs = 2000;
  opt.jobs = 1;
  try {
    delaylab::ExperimentDocument doc = delaylab::ExperimentDocument::parse_string(text, "fuzz.toml");
    std::istringstream lines(text);
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("#set ", 0) == 0) doc.set(line.substr(5));
      if (line == "#reduced") opt.reduced = true;
    }
    if (over_budget(doc)) return 0;
    const auto checked = delaylab::cli::check_document(std::move(doc), opt, registry());
    // what summary.json records of it must be JSON text (a byte that is not UTF-8 is a type error)
    (void)checked.base().to_json().dump();
  } catch (const delaylab::Error&) {
    // a refusal with a message: what the user sees, exit code 2
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_experiment: an internal error escaped: %s\n", e.what());
    std::abort();
  }
  return 0;
}
