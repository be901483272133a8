// The result store of a grid: one SQLite file (results.sqlite) into which a
// run commits each finished chunk (chunks.hpp) in a transaction of its own
// (WAL; synchronous as StoreDurability below says), so that a kill, even
// SIGKILL, loses at most the chunks in flight. `delaylab run --resume`
// continues from it, `--shard K/N` fills one with every N-th chunk, and
// `delaylab merge` reads several.
//
// Schema (format 1; docs/cluster.md):
//   meta(key TEXT PRIMARY KEY, value TEXT)  format, tool, plugin_abi,
//       identity (hash), plugins, cells, replicates, chunk_runs, chunks,
//       keep_runs, shard ("K/N"), byte_order, experiment (the resolved first
//       cell, JSON), experiment_file, source (the file's text), overrides
//       (JSON), reduced
//   chunks(chunk INTEGER PRIMARY KEY, first_run, runs, seconds,
//          partials BLOB, records BLOB)   per cell of the chunk: cell, runs,
//       failed, and (n, mean, M2) of each metric; with keep_runs, per run:
//       key, status, metrics (little-endian u64 / IEEE doubles)
//   failures(run INTEGER PRIMARY KEY, chunk, cell, replicate, key, status,
//            sample, signal, plugin, message)   every failed run with
//       keep_runs, else the first of each cell within each chunk
//   traces(cell, replicate, chunk, names, data BLOB, PRIMARY KEY(cell, replicate))
//       the runs the plots show: column names (JSON) and columns
//
// The identity is a hash of everything the results depend on: the tool's
// version and plugin ABI, every cell's resolved experiment (plugins with
// their versions and every parameter, defaults included; not the file's
// path) and coordinates, the replicates, the chunking and keep_runs. A store
// whose identity differs from the experiment's is refused, with the reason.
#pragma once

#include "chunks.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

struct sqlite3;

namespace delaylab {

struct StoreIdentity {
  std::string hash;             // 16 hex digits
  std::string tool;             // delaylab's version
  std::uint32_t plugin_abi = 0;
  nlohmann::json plugins;       // [{kind, name, version}] over every cell, sorted
  std::size_t cells = 0, chunk_runs = 0, chunks = 0;
  long replicates = 0;
  bool keep_runs = true;
};

// The identity of a grid run in chunks of `plan` (see above).
StoreIdentity identity_of(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, bool keep_runs);

// What `delaylab merge` needs to rebuild the experiment the store was made from.
struct StoreOrigin {
  std::string experiment_file;  // as given on the command line
  std::string source;           // the file's text
  std::vector<std::string> overrides;
  bool reduced = false;
  nlohmann::json experiment;    // the resolved first cell, for people reading the store
};

struct ShardSpec {
  std::size_t index = 0, count = 1;  // shard index of count; 0 of 1: the whole grid
  std::string str() const { return std::to_string(index) + "/" + std::to_string(count); }
};

// What a committed chunk survives. `power_cut`: the store waits for the disk
// when the WAL is folded into the file (synchronous = NORMAL), so that a
// power cut or an OS crash leaves it consistent, at most its last chunks
// lost. `process_kill`: it never waits (synchronous = OFF); a killed process
// (SIGKILL included) loses nothing it committed, but a power cut may tear
// the store, which is then refused as damaged. Either way the empty store
// is made without waiting: before its first chunk there is nothing to lose.
enum class StoreDurability { process_kill, power_cut };

class ResultStore {
 public:
  // A new store at `file` (which must not exist).
  static ResultStore create(const std::filesystem::path& file, const StoreIdentity& identity,
                            const StoreOrigin& origin, const ShardSpec& shard,
                            StoreDurability durability = StoreDurability::power_cut);
  // An existing store; throws ConfigError naming the file when it is not one.
  // Read-only (`writable` false) opens it with SQLite's mode=ro, and as
  // immutable when no writer's -wal file lies beside it, so that a store on
  // a read-only mount or in a folder one cannot write is read as it is.
  static ResultStore open(const std::filesystem::path& file, bool writable);
  // Whether `file` is a store that holds nothing yet: 0 bytes, or an SQLite
  // file without a table (a run killed while it created the store). Such a
  // store is no work done. False for anything else, a foreign file included.
  static bool holds_nothing(const std::filesystem::path& file);
  ResultStore(ResultStore&&) noexcept;
  ResultStore& operator=(ResultStore&&) noexcept;
  ~ResultStore();  // closes it (the WAL is folded into the file)

  const std::filesystem::path& file() const noexcept { return file_; }
  const StoreIdentity& identity() const noexcept { return identity_; }
  const StoreOrigin& origin() const noexcept { return origin_; }
  const ShardSpec& shard() const noexcept { return shard_; }

  // Why this store's results are not results of `expected` ("" if they are):
  // another tool version, plugin ABI, plugin version, grid size or
  // experiment, said in a sentence.
  std::string mismatch(const StoreIdentity& expected) const;

  // Commits one chunk in one transaction.
  void commit(const ChunkResult& chunk);
  // The committed chunks, in index order.
  std::vector<std::size_t> chunks() const;
  // Hands every committed chunk, in index order, to `each`. Every row is
  // checked against the store's plan first: a row delaylab cannot have
  // written throws ConfigError "damaged store: FILE: table T, row R: …".
  void load(const std::function<void(ChunkResult&&)>& each) const;
  void load(GridAccumulator& accumulator) const;

 private:
  ResultStore() = default;
  void read_meta();
  // Refuses (damaged store) a chunk index that is not one of this store's chunks.
  void check_chunk_index(std::int64_t k, const std::string& where) const;
  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  StoreIdentity identity_;
  StoreOrigin origin_;
  ShardSpec shard_;
};

// The store's name in an output folder.
inline constexpr const char* store_file_name = "results.sqlite";

}  // namespace delaylab
