// `delaylab merge OUT STORE...`: the outputs of a grid run in shards
// (`delaylab run EXP --shard K/N`), byte-identical to those of one process.
//
// The experiment is rebuilt from what the first store keeps (the file's
// text, path, overrides and --reduced) against the plugins found here, and
// every store must hold results of that experiment (its identity,
// result_store.hpp), be one of the same N shards, and be complete; a missing,
// duplicated, unfinished or foreign shard is named and nothing is written.
// OUT is one generation (output_generation.hpp) and gets a results.sqlite
// of the whole grid, as a run of one process does.
#include "common.hpp"
#include "interrupt.hpp"
#include "run_steps.hpp"

#include "result_store.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <iterator>
#include <limits>
#include <map>

namespace delaylab::cli {

namespace fs = std::filesystem;

int command_merge(const fs::path& out, const std::vector<fs::path>& files, const RunOptions& merge_opt,
                  const CommonOptions& common) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<ResultStore> stores;
  for (const fs::path& f : files) stores.push_back(ResultStore::open(f, false));
  const ResultStore& first = stores.front();
  const StoreOrigin& origin = first.origin();

  // the experiment, as the first shard ran it
  RunOptions opt = merge_opt;
  opt.file = origin.experiment_file;
  opt.overrides = origin.overrides;
  opt.reduced = origin.reduced;
  opt.max_runs = std::numeric_limits<long>::max();  // the shards ran it already
  const PluginRegistry reg = load_registry(common);
  ExperimentDocument doc = ExperimentDocument::parse_text(origin.source, origin.experiment_file);
  for (const auto& s : origin.overrides) doc.set(s);
  PreparedRun p = prepare_run(std::move(doc), opt, reg, !opt.quiet);
  RunnerOptions ro = runner_options(p, opt);
  ro.progress = Progress::none;
  const ChunkPlan plan = plan_chunks(p.cells, p.base().replicates, ro);
  const StoreIdentity expected = identity_of(p.cells, plan, ro.keep_runs);

  // every store a shard of this grid, each shard once, each complete
  const std::size_t n = first.shard().count;
  std::map<std::size_t, const ResultStore*> by_index;
  for (const ResultStore& s : stores) {
    const std::string at = s.file().string() + ": ";
    if (const std::string why = s.mismatch(expected); !why.empty())
      throw ConfigError(at + "not a shard of this grid: " + why + " (the grid is the one " + first.file().string() +
                        " was made from: " + origin.experiment_file + ")");
    if (s.shard().count != n)
      throw ConfigError(at + "shard " + s.shard().str() + ", and " + first.file().string() + " is shard " +
                        first.shard().str() + ": the shards of one merge split the grid the same way");
    const auto [it, fresh] = by_index.emplace(s.shard().index, &s);
    if (!fresh)
      throw ConfigError(at + "shard " + s.shard().str() + " is given twice: here and as " + it->second->file().string());
    const std::vector<std::size_t> want = plan.shard(s.shard().index, n), have = s.chunks();
    std::vector<std::size_t> lacking;
    std::set_difference(want.begin(), want.end(), have.begin(), have.end(), std::back_inserter(lacking));
    if (lacking.empty() && have != want)
      throw ConfigError(at + "shard " + s.shard().str() + " holds chunks of another shard; run it again without --resume");
    if (!lacking.empty())
      throw ConfigError(at + "shard " + s.shard().str() + " is not finished: " +
                        std::to_string(lacking.size()) + " of its " + std::to_string(want.size()) +
                        " chunks are missing; finish it with `delaylab run " + s.origin().experiment_file +
                        " --shard " + s.shard().str() + " --resume` (and its --out, --set and --reduced)");
  }
  if (by_index.size() != n) {
    std::string missing;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n; ++k)
      if (!by_index.count(k)) {
        if (++count <= 10) missing += (missing.empty() ? "" : ", ") + std::to_string(k) + "/" + std::to_string(n);
      }
    throw ConfigError("merge: " + std::to_string(count) + " of the grid's " + std::to_string(n) +
                      " shards are missing: " + missing + (count > 10 ? ", …" : "") +
                      "; name every shard's results.sqlite");
  }

  throw_if_interrupted();
  OutputGeneration generation(out, "run " + p.base().name);
  GridAccumulator acc(plan, ro.keep_runs);
  {
    ResultStore whole = ResultStore::create(generation.staging() / store_file_name, expected,
                                            {opt.file.string(), p.document.source_text(), opt.overrides, opt.reduced,
                                             p.base().to_json()},
                                            ShardSpec{});
    for (const auto& [k, s] : by_index) {
      throw_if_interrupted();
      s->load([&](ChunkResult&& c) {
        whole.commit(c);
        acc.add(std::move(c));
      });
    }
  }  // closed before the generation is swapped in
  if (!acc.complete())
    throw Error("merge: the shards hold " + std::to_string(acc.chunks_done()) + " of " + std::to_string(plan.count()) +
                " chunks");
  GridResult result = grid_result(std::move(acc));
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const RunOutcome outcome = write_run_outputs(p, opt, reg, result, generation.staging(), generation.target(), &generation);
  return outcome.exit_code;
}

}  // namespace delaylab::cli
