// Chunks and their aggregation (chunks.hpp), and the result store's
// identity checks (result_store.hpp): per-chunk moments combined in chunk
// order give the same bits whatever order the chunks arrive in, agree with
// a two-pass computation to rounding, and a store says why it is another
// grid's.
#include "chunks.hpp"
#include "result_store.hpp"

#include <delaylab/errors.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <unistd.h>
#include <vector>

using namespace delaylab;
namespace fs = std::filesystem;

namespace {

// 3 cells × 50 replicates of made-up metrics; some runs failed, some values not finite.
std::vector<RunRecord> made_up_runs() {
  std::vector<RunRecord> runs(150);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> value(3.0, 2.0);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    RunRecord& r = runs[i];
    r.cell = i / 50;
    r.replicate = static_cast<long>(i % 50);
    for (std::size_t m = 0; m < Metrics::count; ++m) r.metrics[m] = value(rng) * double(1 + r.cell * 1000);
    if (i % 17 == 3) r.status.code = RunStatus::Code::failed;
    if (i % 13 == 5) r.metrics[0] = std::nan("");
  }
  return runs;
}

std::vector<ChunkResult> chunks_of(const ChunkPlan& plan, const std::vector<RunRecord>& runs) {
  std::vector<ChunkResult> out;
  for (std::size_t k = 0; k < plan.count(); ++k) {
    const auto [first, last] = plan.range(k);
    ChunkResult c;
    c.index = k;
    c.runs.assign(runs.begin() + static_cast<std::ptrdiff_t>(first), runs.begin() + static_cast<std::ptrdiff_t>(last));
    c.cells = fold_runs(c.runs);
    out.push_back(std::move(c));
  }
  return out;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("chunks: a fixed cut of the runs, and shards that partition it") {
  const ChunkPlan plan(3, 50, 16);
  CHECK(plan.count() == 10);  // 150 runs: 9 of 16, one of 6
  CHECK(plan.range(0) == std::pair<std::uint64_t, std::uint64_t>{0, 16});
  CHECK(plan.range(9) == std::pair<std::uint64_t, std::uint64_t>{144, 150});
  std::vector<int> seen(plan.count(), 0);
  for (std::size_t k = 0; k < 4; ++k)
    for (const std::size_t c : plan.shard(k, 4)) ++seen[c];
  CHECK(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
  CHECK(chunk_runs(2000) == 500);
  CHECK(chunk_runs(10) == 1024);
  CHECK(chunk_runs(10000000) == 1);
}

TEST_CASE("chunks: moments combined in chunk order are the same bits for any order of arrival") {
  const std::vector<RunRecord> runs = made_up_runs();
  const ChunkPlan plan(3, 50, 16);
  auto in_order = chunks_of(plan, runs);
  auto reversed = chunks_of(plan, runs);
  std::reverse(reversed.begin(), reversed.end());
  GridAccumulator a(plan, true), b(plan, false);
  for (auto& c : in_order) a.add(std::move(c));
  for (auto& c : reversed) b.add(std::move(c));
  REQUIRE(a.complete());
  REQUIRE(b.complete());
  for (std::size_t cell = 0; cell < 3; ++cell) {
    const auto& x = a.totals()[cell];
    const auto& y = b.totals()[cell];
    CHECK(x.runs == 50);
    CHECK(x.failed == y.failed);
    for (std::size_t m = 0; m < Metrics::count; ++m) {
      CHECK(x.metrics[m].n == y.metrics[m].n);
      CHECK(same_bits(x.metrics[m].mean, y.metrics[m].mean));
      CHECK(same_bits(x.metrics[m].m2, y.metrics[m].m2));
    }
  }
  // with keep_runs every record is in place; without, only the first failure of each cell
  CHECK(a.runs().size() == runs.size());
  CHECK(a.runs()[77].metrics[1] == runs[77].metrics[1]);
  CHECK(b.runs().empty());
  CHECK(b.failures().size() == 3);
  CHECK(b.failures().front().replicate == 3);
}

TEST_CASE("chunks: the combined moments are the two-pass mean and variance, to rounding") {
  const std::vector<RunRecord> runs = made_up_runs();
  for (const std::size_t per : {1, 7, 50, 64, 150}) {
    INFO("runs a chunk: " << per);
    const ChunkPlan plan(3, 50, per);
    GridAccumulator acc(plan, false);
    for (auto& c : chunks_of(plan, runs)) acc.add(std::move(c));
    for (std::size_t cell = 0; cell < 3; ++cell) {
      double s = 0;
      std::size_t n = 0;
      for (std::size_t r = 0; r < 50; ++r) {
        const RunRecord& rec = runs[cell * 50 + r];
        if (rec.status.ok() && std::isfinite(rec.metrics[0])) s += rec.metrics[0], ++n;
      }
      const double mean = s / double(n);
      double s2 = 0;
      for (std::size_t r = 0; r < 50; ++r) {
        const RunRecord& rec = runs[cell * 50 + r];
        if (rec.status.ok() && std::isfinite(rec.metrics[0])) s2 += (rec.metrics[0] - mean) * (rec.metrics[0] - mean);
      }
      const Moments& mo = acc.totals()[cell].metrics[0];
      CHECK(mo.n == n);
      CHECK(mo.mean == Approx(mean).epsilon(1e-13));
      CHECK(mo.m2 == Approx(s2).epsilon(1e-12));
    }
  }
}

TEST_CASE("chunks: a chunk added twice or beyond the grid is refused") {
  const ChunkPlan plan(3, 50, 16);
  GridAccumulator acc(plan, false);
  auto chunks = chunks_of(plan, made_up_runs());
  acc.add(chunks[2]);
  CHECK_THROWS_WITH(acc.add(chunks[2]), Catch::Contains("chunk 2 was added twice"));
  ChunkResult beyond;
  beyond.index = 10;
  CHECK_THROWS_WITH(acc.add(beyond), Catch::Contains("beyond the grid's 10 chunks"));
}

TEST_CASE("result store: another tool, plugin version or grid is named as the reason it is refused") {
  const fs::path dir = fs::temp_directory_path() / ("delaylab_chunks_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  StoreIdentity id;
  id.hash = "0123456789abcdef";
  id.tool = "1.2.3";
  id.plugin_abi = 4;
  id.plugins = nlohmann::json::array({{{"kind", "predictor"}, {"name", "smith"}, {"version", "1.0.0"}}});
  id.cells = 3;
  id.replicates = 50;
  id.chunk_runs = 16;
  id.chunks = 10;
  {
    ResultStore s = ResultStore::create(dir / "results.sqlite", id, StoreOrigin{}, ShardSpec{1, 4});
    auto chunks = chunks_of(ChunkPlan(3, 50, 16), made_up_runs());
    s.commit(chunks[1]);
    s.commit(chunks[5]);
  }
  const ResultStore s = ResultStore::open(dir / "results.sqlite", false);
  CHECK(s.shard().str() == "1/4");
  CHECK(s.chunks() == std::vector<std::size_t>{1, 5});
  CHECK(s.mismatch(id).empty());
  StoreIdentity other = id;
  other.hash = "fedcba9876543210";
  other.tool = "1.2.4";
  CHECK(s.mismatch(other) == "it was written by delaylab 1.2.3, and this is delaylab 1.2.4");
  other.tool = id.tool;
  other.plugins[0]["version"] = "1.1.0";
  CHECK(s.mismatch(other) == "it was written with predictor 'smith' version 1.0.0, and this one is version 1.1.0");
  other.plugins = id.plugins;
  other.replicates = 60;
  CHECK_THAT(s.mismatch(other), Catch::Contains("3 cell(s) × 50 replicate(s), and this experiment has 3 × 60"));
  other.replicates = id.replicates;
  CHECK_THAT(s.mismatch(other), Catch::Contains("it holds another experiment"));
  // what was committed comes back as it went in
  std::vector<ChunkResult> loaded;
  s.load([&](ChunkResult&& c) { loaded.push_back(std::move(c)); });
  REQUIRE(loaded.size() == 2);
  const auto expected = chunks_of(ChunkPlan(3, 50, 16), made_up_runs());
  CHECK(loaded[1].index == 5);
  REQUIRE(loaded[1].cells.size() == expected[5].cells.size());
  CHECK(same_bits(loaded[1].cells[0].metrics[3].m2, expected[5].cells[0].metrics[3].m2));
  CHECK(loaded[1].runs.size() == expected[5].runs.size());
  CHECK(same_bits(loaded[1].runs[4].metrics[2], expected[5].runs[4].metrics[2]));
  fs::remove_all(dir);
}

TEST_CASE("chunks: a run whose metric overflowed to +inf makes its cell's mean +inf, in any chunking") {
  // Issue 24 §5: runs' +∞ were left out of the cell's moments like NaNs, so
  // a cell of overflowed runs had no mean (n = 0) and a cell with one had
  // the small mean of the others. NaN (undefined) is still left out.
  std::vector<RunRecord> runs = made_up_runs();
  for (std::size_t r = 0; r < 50; ++r) runs[r].metrics[1] = std::numeric_limits<double>::infinity();  // cell 0: all
  runs[50 + 20].metrics[1] = std::numeric_limits<double>::infinity();                                 // cell 1: one
  runs[100 + 7].metrics[2] = -std::numeric_limits<double>::infinity();                                // cell 2: ±∞
  runs[100 + 30].metrics[2] = std::numeric_limits<double>::infinity();
  for (const std::size_t per : {1, 7, 50, 150}) {
    INFO("runs a chunk: " << per);
    const ChunkPlan plan(3, 50, per);
    GridAccumulator acc(plan, false);
    for (auto& c : chunks_of(plan, runs)) acc.add(std::move(c));
    REQUIRE(acc.complete());
    const auto ok_runs = [&](std::size_t cell) {
      std::uint64_t n = 0;
      for (std::size_t r = 0; r < 50; ++r) n += runs[cell * 50 + r].status.ok();
      return n;
    };
    CHECK(acc.totals()[0].metrics[1].n == ok_runs(0));
    CHECK(acc.totals()[0].metrics[1].mean == std::numeric_limits<double>::infinity());
    CHECK(acc.totals()[1].metrics[1].mean == std::numeric_limits<double>::infinity());
    CHECK(acc.totals()[1].metrics[1].n == ok_runs(1));
    CHECK(std::isnan(acc.totals()[2].metrics[2].mean));  // +∞ and −∞: no mean
    CHECK(std::isfinite(acc.totals()[1].metrics[0].mean));  // the other metrics as before
  }
}
