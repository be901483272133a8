// A result store that delaylab did not write as it is (edited with sqlite3,
// cut short, left empty by a kill) is refused with exit 2 and "damaged
// store: FILE: table T, row R", never trusted: no crash, no write out of
// bounds, no merged cells.csv with a made-up status. An empty store is no
// work done (--resume runs the whole grid), and stores on a read-only mount
// merge as they are.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>

#include <sqlite3.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>

namespace fs = std::filesystem;

namespace {

// 2 cells × 60 replicates in 3 chunks of 50 runs; shard 0/2 holds chunks 0 and 2.
const std::string grid_file = itest::experiment("store_grid.toml").string();

void sql(const fs::path& store, const std::string& statements) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(store.c_str(), &db) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, statements.c_str(), nullptr, nullptr, &err);
  INFO(statements << ": " << (err ? err : ""));
  sqlite3_free(err);
  sqlite3_close(db);
  REQUIRE(rc == SQLITE_OK);
}

struct Shards {
  fs::path root, s0, s1, whole;
};

// The two shards and the whole grid, run once per test process.
const Shards& shards() {
  static const Shards s = [] {
    const fs::path root = itest::fresh_dir("store_shards_" + std::to_string(::getpid()));
    for (const auto& [shard, dir] : {std::pair{"0/2", "s0"}, std::pair{"1/2", "s1"}})
      REQUIRE(itest::delaylab({"run", grid_file, "--shard", shard, "--out", (root / dir).string(), "-q"}).exit_code == 0);
    REQUIRE(itest::delaylab({"run", grid_file, "--out", (root / "whole").string(), "-q"}).exit_code == 0);
    return Shards{root, root / "s0" / "results.sqlite", root / "s1" / "results.sqlite", root / "whole" / "results.sqlite"};
  }();
  return s;
}

// One edit of a store, the table and row the refusal must name.
struct Damage {
  const char* what;
  const char* sql;
  const char* names;
};

const Damage damages[] = {
    {"a cell index out of range in the partials",
     "UPDATE chunks SET partials = CAST(x'ff00000000000000' || substr(partials, 9) AS BLOB) WHERE chunk = 0",
     "table chunks, row 0"},
    {"extra per-run records", "UPDATE chunks SET records = CAST(records || substr(records, 1, 104) AS BLOB) WHERE chunk = 2",
     "table chunks, row 2"},
    {"records cut short", "UPDATE chunks SET records = CAST(substr(records, 1, 100) AS BLOB) WHERE chunk = 0",
     "table chunks, row 0"},
    {"a chunk index beyond the plan", "UPDATE chunks SET chunk = 9 WHERE chunk = 2", "table chunks, row 9"},
    {"a chunk of another shard", "UPDATE chunks SET chunk = 1, first_run = 50 WHERE chunk = 2", "table chunks, row 1"},
    {"meta replicates 0", "UPDATE meta SET value = '0' WHERE key = 'replicates'", "table meta, row 'replicates'"},
    {"meta replicates changed", "UPDATE meta SET value = '70' WHERE key = 'replicates'", "table meta"},
    {"meta replicates not a number", "UPDATE meta SET value = '-1' WHERE key = 'replicates'",
     "table meta, row 'replicates'"},
    {"meta chunks 0", "UPDATE meta SET value = '0' WHERE key = 'chunks'", "table meta, row 'chunks'"},
    {"meta shard beyond its count", "UPDATE meta SET value = '5/2' WHERE key = 'shard'", "table meta, row 'shard'"},
    {"a chunk's first_run changed", "UPDATE chunks SET first_run = 3 WHERE chunk = 2", "table chunks, row 2"},
    {"a chunk's runs changed", "UPDATE chunks SET runs = 7 WHERE chunk = 2", "table chunks, row 2"},
    {"a run status that does not exist",
     "UPDATE chunks SET records = CAST(substr(records, 1, 8) || x'6300000000000000' || substr(records, 17) AS BLOB)"
     " WHERE chunk = 0",
     "table chunks, row 0, its record of run 0: status 99"},
    {"a failed run without its message",
     "UPDATE chunks SET records = CAST(substr(records, 1, 8) || x'0300000000000000' || substr(records, 17) AS BLOB)"
     " WHERE chunk = 0",
     "table chunks, row 0, its record of run 0"},
    {"a failure of a cell out of range", "INSERT INTO failures VALUES(5, 0, 99, 0, 0, 3, 0, 'y', 'p', 'm')",
     "table failures, row 5"},
    {"a failure of a run that did not fail", "INSERT INTO failures VALUES(5, 0, 0, 5, 0, 3, 0, 'y', 'p', 'm')",
     "table failures, row 5"},
    {"a failure with a status that does not exist", "INSERT INTO failures VALUES(5, 0, 0, 5, 0, 42, 0, 'y', 'p', 'm')",
     "table failures, row 5"},
    {"a trace claiming 2^56 values",
     "INSERT INTO traces VALUES(0, 1, 0, '[\"t\"]', x'ffffffffffffff00ffffffffffffff00')",
     "table traces, row (cell 0, replicate 1)"},
    {"a trace of a run of another chunk", "INSERT INTO traces VALUES(1, 50, 0, '[]', x'0000000000000000')",
     "table traces, row (cell 1, replicate 50)"},
    {"a partial whose moments were edited",
     "UPDATE chunks SET partials = CAST(substr(partials, 1, 32) || x'0000000000000040' || substr(partials, 41) AS BLOB)"
     " WHERE chunk = 0",
     "table chunks, row 0: its partial of cell 0 is not its records folded"},
};

}  // namespace

TEST_CASE("store: merge refuses a damaged shard store with exit 2, naming the table and row", "[store]") {
  const Shards& s = shards();
  for (const Damage& d : damages) {
    SECTION(d.what) {
      const fs::path dir = itest::fresh_dir("store_damaged_merge");
      const fs::path store = dir / "results.sqlite";
      fs::copy_file(s.s0, store);
      sql(store, d.sql);
      const auto r = itest::delaylab({"merge", (dir / "merged").string(), store.string(), s.s1.string(), "-q"});
      INFO(r.err);
      CHECK(r.exit_code == 2);
      CHECK_THAT(r.err, Catch::Contains("damaged store: " + store.string()));
      CHECK_THAT(r.err, Catch::Contains(d.names));
      CHECK_FALSE(fs::exists(dir / "merged"));  // nothing half-written
    }
  }
}

TEST_CASE("store: --resume refuses a damaged store with exit 2 and keeps it as it was", "[store]") {
  const Shards& s = shards();
  for (const Damage& d : damages) {
    SECTION(d.what) {
      const fs::path dir = itest::fresh_dir("store_damaged_resume");
      fs::create_directory(dir / ".out.partial");
      const fs::path store = dir / ".out.partial" / "results.sqlite";
      fs::copy_file(s.whole, store);
      // a chunk left to run, and the damage aimed at the whole grid's rows
      sql(store, "DELETE FROM chunks WHERE chunk = 1; DELETE FROM meta WHERE key = 'shard';"
                 "INSERT INTO meta VALUES('shard', '0/1');");
      sql(store, d.sql);
      const auto r = itest::delaylab({"run", grid_file, "--out", (dir / "out").string(), "--resume", "-q"});
      INFO(r.err);
      CHECK(r.exit_code == 2);
      CHECK_THAT(r.err, Catch::Contains("damaged store: " + store.string()));
      CHECK_FALSE(fs::exists(dir / "out"));
      CHECK(fs::exists(store));  // the user's to look at
    }
  }
}

TEST_CASE("store: a store that holds nothing yet (a kill at its creation) is no work done and --resume runs the grid",
          "[store]") {
  const Shards& s = shards();
  for (const bool header_only : {false, true}) {
    DYNAMIC_SECTION((header_only ? "an SQLite header, no table" : "0 bytes")) {
      const fs::path dir = itest::fresh_dir("store_empty_resume");
      fs::create_directory(dir / ".out.partial");
      const fs::path store = dir / ".out.partial" / "results.sqlite";
      if (header_only)
        sql(store, "PRAGMA page_size = 65536; PRAGMA journal_mode = WAL;");
      else
        std::ofstream{store};
      const auto r = itest::delaylab({"run", grid_file, "--out", (dir / "out").string(), "--resume", "-q"});
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      CHECK_THAT(r.err, Catch::Contains("holds an empty result store; running the whole grid"));
      CHECK(itest::read_text(dir / "out" / "cells.csv") == itest::read_text(s.whole.parent_path() / "cells.csv"));
    }
  }
  SECTION("a file that is not a store is still refused") {
    const fs::path dir = itest::fresh_dir("store_foreign_resume");
    fs::create_directory(dir / ".out.partial");
    std::ofstream{dir / ".out.partial" / "results.sqlite"} << "not a database";
    const auto r = itest::delaylab({"run", grid_file, "--out", (dir / "out").string(), "--resume", "-q"});
    CHECK(r.exit_code == 2);
  }
}

TEST_CASE("store: merge reads stores without writing beside them (mode=ro), on a read-only mount too", "[store]") {
  const Shards& s = shards();
  const fs::path dir = itest::fresh_dir("store_read_only");
  fs::create_directory(dir / "in");
  fs::copy_file(s.s0, dir / "in" / "s0.sqlite");
  fs::copy_file(s.s1, dir / "in" / "s1.sqlite");
  const auto r = itest::delaylab(
      {"merge", (dir / "merged").string(), (dir / "in" / "s0.sqlite").string(), (dir / "in" / "s1.sqlite").string(), "-q"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(itest::read_text(dir / "merged" / "cells.csv") == itest::read_text(s.whole.parent_path() / "cells.csv"));
  // an open for reading that could write would leave a -shm (WAL index) file beside each store
  std::vector<std::string> beside;
  for (const auto& e : fs::directory_iterator(dir / "in")) beside.push_back(e.path().filename().string());
  std::sort(beside.begin(), beside.end());
  CHECK(beside == std::vector<std::string>{"s0.sqlite", "s1.sqlite"});

  // a read-only bind mount, in a user and mount namespace of its own (where
  // root's writes are refused too); skipped where namespaces are not allowed
  if (std::system("unshare -rm true 2>/dev/null") != 0) {
    WARN("unshare -rm is not allowed here: the read-only mount case is skipped");
    return;
  }
  const std::string in = (dir / "in").string();
  const std::string script = "mount --bind '" + in + "' '" + in + "' && mount -o remount,bind,ro '" + in + "' && ! touch '" +
                             in + "/probe' 2>/dev/null && exec '" + itest::cli_path().string() + "' merge '" +
                             (dir / "merged_ro").string() + "' '" + in + "/s0.sqlite' '" + in + "/s1.sqlite' -q";
  const auto ro = itest::run("/usr/bin/unshare", {"-rm", "sh", "-c", script});
  INFO(ro.err);
  REQUIRE(ro.exit_code == 0);
  CHECK(itest::read_text(dir / "merged_ro" / "cells.csv") == itest::read_text(s.whole.parent_path() / "cells.csv"));
}
