#include "result_store.hpp"
#include "parallel.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <tuple>

namespace delaylab {

namespace fs = std::filesystem;

namespace {

constexpr int store_format = 1;

// FNV-1a, 64 bits: an identity check against mistakes, not against forgery.
struct Hash64 {
  std::uint64_t h = 14695981039346656037ull;
  void add(std::string_view s) {
    for (const unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xff) * 1099511628211ull;  // a separator, so that ("ab","c") ≠ ("a","bc")
  }
  std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
  }
};

// Little-endian encoding of the BLOBs (the machines we run on).
class Writer {
 public:
  void u64(std::uint64_t v) { bytes_.append(reinterpret_cast<const char*>(&v), 8); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  const std::string& bytes() const noexcept { return bytes_; }

 private:
  std::string bytes_;
};

// What a store holds that delaylab could not have written: refused, never
// used (exit 2), naming the file, the table and the row.
[[noreturn]] void damaged(const fs::path& file, const std::string& where, const std::string& what) {
  throw ConfigError("damaged store: " + file.string() + ": " + where + ": " + what +
                    "; delaylab did not write this: run the grid (or the shard) again without --resume");
}

class Reader {
 public:
  Reader(const void* data, int size, const fs::path& file, std::string where)
      : p_(static_cast<const char*>(data)), end_(p_ + std::max(0, size)), file_(file), where_(std::move(where)) {}
  std::uint64_t u64() {
    if (end_ - p_ < 8) damaged(file_, where_, "the record is cut short");
    std::uint64_t v;
    std::memcpy(&v, p_, 8);
    p_ += 8;
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  // A count of `item` values of 8 bytes each that the rest of the blob must hold (checked before allocating).
  std::size_t count(const char* item) {
    const std::uint64_t n = u64();
    if (n > std::uint64_t(end_ - p_) / 8)
      damaged(file_, where_, "it claims " + std::to_string(n) + " " + item + ", and " +
                                 std::to_string((end_ - p_) / 8) + " are left in it");
    return static_cast<std::size_t>(n);
  }
  bool done() const noexcept { return p_ == end_; }
  std::size_t size() const noexcept { return static_cast<std::size_t>(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
  fs::path file_;
  std::string where_;
};

class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const fs::path& file) : file_(file) {
    // what delaylab asks of its own schema: a table or column missing is a store delaylab did not write
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) {
      const int code = sqlite3_errcode(db) & 0xff;
      if (code == SQLITE_ERROR)
        throw ConfigError("damaged store: " + file_.string() + ": " + sqlite3_errmsg(db) +
                          " (delaylab writes every table and column of its format)");
      fail(db);
    }
  }
  ~Statement() { sqlite3_finalize(s_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(s_, i, v)); }
  Statement& bind(int i, double v) { return check(sqlite3_bind_double(s_, i, v)); }
  Statement& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& blob(int i, const std::string& v) {
    return check(sqlite3_bind_blob(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& null(int i) { return check(sqlite3_bind_null(s_, i)); }
  // true: a row is there
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) fail(sqlite3_db_handle(s_));
    return false;
  }
  void run() {
    step();
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  std::int64_t integer(int i) const { return sqlite3_column_int64(s_, i); }
  double real(int i) const { return sqlite3_column_double(s_, i); }
  bool is_null(int i) const { return sqlite3_column_type(s_, i) == SQLITE_NULL; }
  std::string text(int i) const {
    const auto* t = sqlite3_column_text(s_, i);
    return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(s_, i))) : "";
  }
  int type(int i) const { return sqlite3_column_type(s_, i); }
  int bytes(int i) const { return sqlite3_column_bytes(s_, i); }
  Reader reader(int i, std::string where) const {
    return Reader(sqlite3_column_blob(s_, i), sqlite3_column_bytes(s_, i), file_, std::move(where));
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail(sqlite3_db_handle(s_));
    return *this;
  }
  [[noreturn]] void fail(sqlite3* db) const {
    const int code = db ? sqlite3_errcode(db) & 0xff : SQLITE_NOMEM;
    if (code == SQLITE_NOTADB) throw ConfigError(file_.string() + ": not a delaylab result store (" + sqlite3_errmsg(db) + ")");
    if (code == SQLITE_CORRUPT || code == SQLITE_FORMAT)
      throw ConfigError("damaged store: " + file_.string() + ": " + sqlite3_errmsg(db));
    throw Error(file_.string() + ": result store: " + (db ? sqlite3_errmsg(db) : "out of memory"));
  }
  sqlite3_stmt* s_ = nullptr;
  fs::path file_;
};

void exec(sqlite3* db, const char* sql, const fs::path& file) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db);
    sqlite3_free(err);
    throw Error(file.string() + ": result store: " + msg);
  }
}

// `file` as an SQLite URI (file:…?query), its path percent-encoded.
std::string uri_of(const fs::path& file, const std::string& query) {
  std::string out = "file:";
  for (const unsigned char c : fs::absolute(file).string()) {
    if (std::isalnum(c) || std::strchr("/-._~", c)) {
      out += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", c);
      out += hex;
    }
  }
  return out + "?" + query;
}

sqlite3* open_db(const fs::path& file, int flags, const std::string& uri = "") {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(uri.empty() ? file.c_str() : uri.c_str(), &db, flags | (uri.empty() ? 0 : SQLITE_OPEN_URI), nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw ConfigError(file.string() + ": cannot open the result store: " + msg);
  }
  sqlite3_busy_timeout(db, 5000);
  return db;
}

std::uint64_t u(std::int64_t v) { return static_cast<std::uint64_t>(v); }
std::int64_t i64(std::uint64_t v) { return static_cast<std::int64_t>(v); }

}  // namespace

StoreIdentity identity_of(const std::vector<ResolvedCell>& cells, const ChunkPlan& plan, bool keep_runs) {
  StoreIdentity id;
  id.tool = version_string;
  id.plugin_abi = plugin_abi_version;
  id.cells = plan.cells();
  id.replicates = plan.replicates();
  id.chunk_runs = plan.chunk_runs();
  id.chunks = plan.count();
  id.keep_runs = keep_runs;
  Hash64 h;
  h.add("delaylab result store " + std::to_string(store_format));
  h.add(id.tool);
  h.add(std::to_string(id.plugin_abi));
  h.add(std::to_string(id.cells) + " cells " + std::to_string(id.replicates) + " replicates " +
        std::to_string(id.chunk_runs) + " runs a chunk " + (keep_runs ? "keep_runs" : "aggregates"));
  // each cell's coordinates and resolved experiment hashed on its own, in
  // parallel (a 10 000-cell grid is 30 MB of JSON), then in cell order
  std::vector<std::string> cell_hashes(cells.size());
  parallel_for_each(std::size_t{0}, cells.size(), [&](std::size_t i) {
    nlohmann::json e = cells[i].experiment->to_json();
    e["experiment"].erase("file");  // where the file lies is not what it says
    Hash64 ch;
    ch.add(cells[i].cell->coords.dump());
    ch.add(e.dump());
    cell_hashes[i] = ch.hex();
  });
  for (const std::string& ch : cell_hashes) h.add(ch);
  std::set<std::tuple<std::string, std::string, std::string>> plugins;
  for (const ResolvedCell& c : cells) {
    const Experiment& x = *c.experiment;
    for (const PluginSpec* s : {&x.plant, &x.predictor, &x.controller})
      plugins.insert({std::string(to_string(s->entry->kind)), s->entry->name, s->entry->version});
    for (const auto& d : x.disturbances)
      plugins.insert({std::string(to_string(d.entry->kind)), d.entry->name, d.entry->version});
  }
  id.plugins = nlohmann::json::array();
  for (const auto& [kind, name, version] : plugins) id.plugins.push_back({{"kind", kind}, {"name", name}, {"version", version}});
  id.hash = h.hex();
  return id;
}

ResultStore ResultStore::create(const fs::path& file, const StoreIdentity& identity, const StoreOrigin& origin,
                                const ShardSpec& shard, StoreDurability durability) {
  if (fs::exists(fs::symlink_status(file))) throw Error(file.string() + ": result store exists already");
  ResultStore s;
  s.file_ = file;
  s.db_ = open_db(file, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  // 64 kB pages: a chunk's records (about 140 kB with keep_runs) in a few pages, not 35 writes.
  // Made without waiting for the disk (synchronous = OFF: six syncs of the file, its journals and
  // its folder, 4 ms of W1's 340): a kill loses nothing the process wrote, and a store that a
  // power cut tore before its first chunk was ever synced is no work lost; it is refused as
  // damaged or found to hold nothing. The chunks then wait for the disk as `durability` says.
  exec(s.db_, "PRAGMA synchronous = OFF; PRAGMA page_size = 65536; PRAGMA journal_mode = WAL;", file);
  exec(s.db_,
       "BEGIN;"
       "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
       "CREATE TABLE chunks(chunk INTEGER PRIMARY KEY, first_run INTEGER NOT NULL, runs INTEGER NOT NULL,"
       " seconds REAL NOT NULL, partials BLOB NOT NULL, records BLOB);"
       "CREATE TABLE failures(run INTEGER PRIMARY KEY, chunk INTEGER NOT NULL, cell INTEGER NOT NULL,"
       " replicate INTEGER NOT NULL, key INTEGER NOT NULL, status INTEGER NOT NULL, sample INTEGER NOT NULL,"
       " signal TEXT NOT NULL, plugin TEXT NOT NULL, message TEXT NOT NULL);"
       "CREATE TABLE traces(cell INTEGER NOT NULL, replicate INTEGER NOT NULL, chunk INTEGER NOT NULL,"
       " names TEXT NOT NULL, data BLOB NOT NULL, PRIMARY KEY(cell, replicate));",
       file);
  Statement put(s.db_, "INSERT INTO meta(key, value) VALUES(?, ?)", file);
  auto meta = [&](const std::string& k, const std::string& v) { put.bind(1, k).bind(2, v).run(); };
  meta("format", std::to_string(store_format));
  meta("tool", identity.tool);
  meta("plugin_abi", std::to_string(identity.plugin_abi));
  meta("identity", identity.hash);
  meta("plugins", identity.plugins.dump());
  meta("cells", std::to_string(identity.cells));
  meta("replicates", std::to_string(identity.replicates));
  meta("chunk_runs", std::to_string(identity.chunk_runs));
  meta("chunks", std::to_string(identity.chunks));
  meta("keep_runs", identity.keep_runs ? "1" : "0");
  meta("shard", shard.str());
  meta("byte_order", std::endian::native == std::endian::little ? "little" : "big");
  meta("experiment", origin.experiment.dump());
  meta("experiment_file", origin.experiment_file);
  meta("source", origin.source);
  meta("overrides", nlohmann::json(origin.overrides).dump());
  meta("reduced", origin.reduced ? "1" : "0");
  exec(s.db_, "COMMIT;", file);
  if (durability == StoreDurability::power_cut) exec(s.db_, "PRAGMA synchronous = NORMAL;", file);
  s.identity_ = identity;
  s.origin_ = origin;
  s.shard_ = shard;
  return s;
}

ResultStore ResultStore::open(const fs::path& file, bool writable) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw ConfigError(file.string() + ": no result store here (" + (fs::exists(file, ec) ? "not a file" : "no such file") + ")");
  ResultStore s;
  s.file_ = file;
  if (writable) {
    s.db_ = open_db(file, SQLITE_OPEN_READWRITE);
  } else {
    // nothing is written, not even the -shm index a WAL store otherwise needs;
    // a store with a -wal file may have a writer: read through it instead
    const bool wal = fs::exists(fs::symlink_status(fs::path(file.string() + "-wal"), ec));
    s.db_ = open_db(file, SQLITE_OPEN_READONLY, uri_of(file, wal ? "mode=ro" : "mode=ro&immutable=1"));
  }
  try {
    s.read_meta();
  } catch (const ConfigError&) {
    throw;
  } catch (const Error& e) {
    throw ConfigError(file.string() + ": not a delaylab result store (" + e.what() + ")");
  }
  if (writable) exec(s.db_, "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;", file);
  return s;
}

bool ResultStore::holds_nothing(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(file, ec))) return false;
  if (fs::file_size(file, ec) == 0 && !ec) return true;
  sqlite3* db = nullptr;
  bool empty = false;
  if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* q = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM sqlite_schema", -1, &q, nullptr) == SQLITE_OK &&
        sqlite3_step(q) == SQLITE_ROW)
      empty = sqlite3_column_int64(q, 0) == 0;
    sqlite3_finalize(q);
  }
  sqlite3_close(db);
  return empty;
}

void ResultStore::read_meta() {
  {  // an SQLite file of someone else's is not a damaged store of ours
    Statement q(db_, "SELECT count(*) FROM sqlite_schema WHERE type = 'table' AND name = 'meta'", file_);
    if (!q.step() || q.integer(0) == 0) throw ConfigError(file_.string() + ": not a delaylab result store (no meta table)");
  }
  std::map<std::string, std::string> m;
  {
    Statement q(db_, "SELECT key, value FROM meta", file_);
    while (q.step()) m[q.text(0)] = q.text(1);
  }
  auto get = [&](const char* k) {
    const auto it = m.find(k);
    if (it == m.end()) throw ConfigError(file_.string() + ": not a delaylab result store (no '" + k + "' in its meta table)");
    return it->second;
  };
  if (get("format") != std::to_string(store_format))
    throw ConfigError(file_.string() + ": a result store of format " + get("format") + ", written by delaylab " +
                      get("tool") + "; this delaylab " + version_string + " reads format " +
                      std::to_string(store_format) + " only");
  const std::string order = std::endian::native == std::endian::little ? "little" : "big";
  if (get("byte_order") != order)
    throw ConfigError(file_.string() + ": a result store written on a " + get("byte_order") +
                      "-endian machine; this one is " + order + "-endian");
  // a count of the plan: digits only, at least `least`, below 2^53 (what
  // delaylab writes; stoull alone takes "-1" and "7 cells")
  const auto count = [&](const char* k, std::uint64_t least) {
    const std::string v = get(k);
    if (v.empty() || v.size() > 15 || v.find_first_not_of("0123456789") != std::string::npos || std::stoull(v) < least)
      damaged(file_, std::string("table meta, row '") + k + "'",
              "'" + v + "' is not a whole number of at least " + std::to_string(least));
    return std::stoull(v);
  };
  const auto flag = [&](const char* k) {
    const std::string v = get(k);
    if (v != "0" && v != "1") damaged(file_, std::string("table meta, row '") + k + "'", "'" + v + "' is neither 0 nor 1");
    return v == "1";
  };
  identity_.tool = get("tool");
  identity_.plugin_abi = static_cast<std::uint32_t>(count("plugin_abi", 0));
  identity_.hash = get("identity");
  identity_.cells = count("cells", 1);
  identity_.replicates = static_cast<long>(count("replicates", 1));
  identity_.chunk_runs = count("chunk_runs", 1);
  identity_.chunks = count("chunks", 1);
  identity_.keep_runs = flag("keep_runs");
  origin_.reduced = flag("reduced");
  // cells × replicates must not wrap, and the chunks must be the plan's
  const std::uint64_t runs = std::uint64_t(identity_.cells) * std::uint64_t(identity_.replicates);
  if (runs / std::uint64_t(identity_.replicates) != identity_.cells ||
      identity_.chunks != (runs + identity_.chunk_runs - 1) / identity_.chunk_runs)
    damaged(file_, "table meta, row 'chunks'",
            std::to_string(identity_.chunks) + " chunks do not split " + std::to_string(identity_.cells) + " cell(s) × " +
                std::to_string(identity_.replicates) + " replicate(s) into chunks of " +
                std::to_string(identity_.chunk_runs) + " runs");
  const std::string shard = get("shard");
  const auto slash = shard.find('/');
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() <= 9 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  if (slash == std::string::npos || !digits(shard.substr(0, slash)) || !digits(shard.substr(slash + 1)) ||
      std::stoull(shard.substr(slash + 1)) == 0 || std::stoull(shard.substr(0, slash)) >= std::stoull(shard.substr(slash + 1)))
    damaged(file_, "table meta, row 'shard'", "'" + shard + "' is not K/N with 0 ≤ K < N");
  shard_.index = std::stoull(shard.substr(0, slash));
  shard_.count = std::stoull(shard.substr(slash + 1));
  const auto json_of = [&](const char* k) {
    try {
      return nlohmann::json::parse(get(k));
    } catch (const nlohmann::json::exception& e) {
      damaged(file_, std::string("table meta, row '") + k + "'", std::string("not JSON (") + e.what() + ")");
    }
  };
  identity_.plugins = json_of("plugins");
  bool plugins_ok = identity_.plugins.is_array();
  for (const auto& p : identity_.plugins)
    plugins_ok = plugins_ok && p.is_object() && p.contains("kind") && p["kind"].is_string() && p.contains("name") &&
                 p["name"].is_string() && p.contains("version") && p["version"].is_string();
  if (!plugins_ok) damaged(file_, "table meta, row 'plugins'", "not a list of {kind, name, version}");
  origin_.experiment = json_of("experiment");
  origin_.experiment_file = get("experiment_file");
  origin_.source = get("source");
  const nlohmann::json overrides = json_of("overrides");
  if (!overrides.is_array() || !std::all_of(overrides.begin(), overrides.end(), [](const auto& o) { return o.is_string(); }))
    damaged(file_, "table meta, row 'overrides'", "not a list of strings");
  origin_.overrides = overrides.get<std::vector<std::string>>();
}

ResultStore::ResultStore(ResultStore&& o) noexcept
    : file_(std::move(o.file_)), db_(std::exchange(o.db_, nullptr)), identity_(std::move(o.identity_)),
      origin_(std::move(o.origin_)), shard_(o.shard_) {}

ResultStore& ResultStore::operator=(ResultStore&& o) noexcept {
  if (this != &o) {
    sqlite3_close(db_);
    file_ = std::move(o.file_);
    db_ = std::exchange(o.db_, nullptr);
    identity_ = std::move(o.identity_);
    origin_ = std::move(o.origin_);
    shard_ = o.shard_;
  }
  return *this;
}

ResultStore::~ResultStore() { sqlite3_close(db_); }

std::string ResultStore::mismatch(const StoreIdentity& expected) const {
  const StoreIdentity& have = identity_;
  if (have.hash == expected.hash) {
    // the hash covers these: rows that disagree with it were edited
    if (have.cells != expected.cells || have.replicates != expected.replicates || have.chunk_runs != expected.chunk_runs ||
        have.chunks != expected.chunks || have.keep_runs != expected.keep_runs || have.tool != expected.tool ||
        have.plugin_abi != expected.plugin_abi)
      damaged(file_, "table meta",
              "its identity " + have.hash + " is this experiment's, and its rows cells, replicates, chunk_runs, "
              "chunks, keep_runs, tool or plugin_abi are not (" + std::to_string(have.cells) + " × " +
                  std::to_string(have.replicates) + " in chunks of " + std::to_string(have.chunk_runs) + ", for " +
                  std::to_string(expected.cells) + " × " + std::to_string(expected.replicates) + " in chunks of " +
                  std::to_string(expected.chunk_runs) + ")");
    return "";
  }
  if (have.tool != expected.tool) return "it was written by delaylab " + have.tool + ", and this is delaylab " + expected.tool;
  if (have.plugin_abi != expected.plugin_abi)
    return "it was written with plugin ABI " + std::to_string(have.plugin_abi) + ", and this delaylab has ABI " +
           std::to_string(expected.plugin_abi);
  std::map<std::string, std::string> was;
  for (const auto& p : have.plugins) was[p["kind"].get<std::string>() + " '" + p["name"].get<std::string>() + "'"] = p["version"];
  for (const auto& p : expected.plugins) {
    const std::string who = p["kind"].get<std::string>() + " '" + p["name"].get<std::string>() + "'";
    const auto it = was.find(who);
    if (it != was.end() && it->second != p["version"].get<std::string>())
      return "it was written with " + who + " version " + it->second + ", and this one is version " +
             p["version"].get<std::string>();
  }
  if (have.cells != expected.cells || have.replicates != expected.replicates)
    return "it holds a grid of " + std::to_string(have.cells) + " cell(s) × " + std::to_string(have.replicates) +
           " replicate(s), and this experiment has " + std::to_string(expected.cells) + " × " +
           std::to_string(expected.replicates);
  if (have.keep_runs != expected.keep_runs)
    return std::string("it was written with keep_runs = ") + (have.keep_runs ? "true" : "false") +
           ", and this experiment has keep_runs = " + (expected.keep_runs ? "true" : "false");
  return "it holds another experiment (its identity is " + have.hash + ", this experiment's " + expected.hash +
         "): the experiment file, a --set, --reduced or the plugins' parameters differ";
}

void ResultStore::commit(const ChunkResult& chunk) {
  Writer partials;
  for (const CellPartial& p : chunk.cells) {
    partials.u64(p.cell);
    partials.u64(p.runs);
    partials.u64(p.failed);
    for (const Moments& m : p.metrics) {
      partials.u64(m.n);
      partials.f64(m.mean);
      partials.f64(m.m2);
    }
  }
  const std::uint64_t first = std::uint64_t(chunk.index) * identity_.chunk_runs;
  exec(db_, "BEGIN IMMEDIATE;", file_);
  try {
    {
      Statement put(db_, "INSERT INTO chunks(chunk, first_run, runs, seconds, partials, records) VALUES(?,?,?,?,?,?)", file_);
      put.bind(1, i64(chunk.index)).bind(2, i64(first)).bind(4, chunk.seconds).blob(5, partials.bytes());
      std::uint64_t runs = 0;
      for (const auto& p : chunk.cells) runs += p.runs;
      put.bind(3, i64(runs));
      if (identity_.keep_runs) {
        Writer records;
        for (const RunRecord& r : chunk.runs) {
          records.u64(r.key);
          records.u64(static_cast<std::uint64_t>(r.status.code));
          for (std::size_t m = 0; m < Metrics::count; ++m) records.f64(r.metrics[m]);
        }
        put.blob(6, records.bytes());
      } else {
        put.null(6);
      }
      put.run();
    }
    Statement fail(db_,
                   "INSERT INTO failures(run, chunk, cell, replicate, key, status, sample, signal, plugin, message)"
                   " VALUES(?,?,?,?,?,?,?,?,?,?)",
                   file_);
    const std::uint64_t R = static_cast<std::uint64_t>(identity_.replicates);
    for (const RunRecord& r : chunk.runs) {
      if (!r.status.failed()) continue;
      fail.bind(1, i64(std::uint64_t(r.cell) * R + std::uint64_t(r.replicate)))
          .bind(2, i64(chunk.index))
          .bind(3, i64(r.cell))
          .bind(4, std::int64_t(r.replicate))
          .bind(5, i64(r.key))
          .bind(6, std::int64_t(r.status.code))
          .bind(7, std::int64_t(r.status.sample))
          .bind(8, r.status.signal)
          .bind(9, r.status.plugin)
          .bind(10, r.status.message)
          .run();
    }
    Statement trace(db_, "INSERT INTO traces(cell, replicate, chunk, names, data) VALUES(?,?,?,?,?)", file_);
    for (const auto& [at, t] : chunk.traces) {
      Writer data;
      data.u64(static_cast<std::uint64_t>(t.samples));
      for (const auto& col : t.columns) {
        data.u64(col.size());
        for (const double v : col) data.f64(v);
      }
      trace.bind(1, i64(at.first)).bind(2, std::int64_t(at.second)).bind(3, i64(chunk.index));
      trace.bind(4, nlohmann::json(t.names).dump()).blob(5, data.bytes()).run();
    }
    exec(db_, "COMMIT;", file_);
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
}

void ResultStore::check_chunk_index(std::int64_t k, const std::string& where) const {
  if (k < 0 || std::uint64_t(k) >= identity_.chunks)
    damaged(file_, where, "chunk " + std::to_string(k) + " is not one of the grid's " + std::to_string(identity_.chunks) +
                              " chunks (0 … " + std::to_string(identity_.chunks - 1) + ")");
  if (std::uint64_t(k) % shard_.count != shard_.index)
    damaged(file_, where, "chunk " + std::to_string(k) + " is not one of shard " + shard_.str() + "'s chunks");
}

std::vector<std::size_t> ResultStore::chunks() const {
  std::vector<std::size_t> out;
  Statement q(db_, "SELECT chunk FROM chunks ORDER BY chunk", file_);
  while (q.step()) {
    check_chunk_index(q.integer(0), "table chunks, row " + std::to_string(q.integer(0)));
    out.push_back(static_cast<std::size_t>(q.integer(0)));
  }
  return out;
}

void ResultStore::load(GridAccumulator& acc) const {
  load([&acc](ChunkResult&& c) { acc.add(std::move(c)); });
}

namespace {

bool known_status(std::int64_t code) {
  return code >= std::int64_t(RunStatus::Code::ok) && code <= std::int64_t(RunStatus::Code::not_run);
}

std::string status_codes() {
  return "0 (ok) … " + std::to_string(int(RunStatus::Code::not_run)) + " (not run)";
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

bool same_partial(const CellPartial& a, const CellPartial& b) {
  if (a.cell != b.cell || a.runs != b.runs || a.failed != b.failed) return false;
  for (std::size_t m = 0; m < a.metrics.size(); ++m)
    if (a.metrics[m].n != b.metrics[m].n || !same_bits(a.metrics[m].mean, b.metrics[m].mean) ||
        !same_bits(a.metrics[m].m2, b.metrics[m].m2))
      return false;
  return true;
}

}  // namespace

// Every row is checked against the plan (meta) before it is used: an index,
// a count, a status or a blob's length that delaylab could not have written
// is refused (damaged), never trusted.
void ResultStore::load(const std::function<void(ChunkResult&&)>& each) const {
  const std::uint64_t R = static_cast<std::uint64_t>(identity_.replicates);
  const ChunkPlan plan(identity_.cells, identity_.replicates, identity_.chunk_runs);
  const auto integer = [&](const Statement& q, int col, const std::string& where, const char* name) {
    if (q.type(col) != SQLITE_INTEGER) damaged(file_, where, std::string("its ") + name + " is not an integer");
    return q.integer(col);
  };
  // failures and traces by chunk, read once
  std::map<std::size_t, std::vector<std::pair<std::uint64_t, RunRecord>>> failures;  // (run, record), in run order
  {
    Statement q(db_,
                "SELECT run, chunk, cell, replicate, key, status, sample, signal, plugin, message FROM failures ORDER BY run",
                file_);
    while (q.step()) {
      const std::string where = "table failures, row " + std::to_string(q.integer(0));
      const std::int64_t run = integer(q, 0, where, "run"), chunk = integer(q, 1, where, "chunk");
      const std::int64_t cell = integer(q, 2, where, "cell"), replicate = integer(q, 3, where, "replicate");
      const std::int64_t status = integer(q, 5, where, "status");
      check_chunk_index(chunk, where);
      if (cell < 0 || std::uint64_t(cell) >= identity_.cells)
        damaged(file_, where, "cell " + std::to_string(cell) + " is not one of the grid's " + std::to_string(identity_.cells));
      if (replicate < 0 || std::uint64_t(replicate) >= R)
        damaged(file_, where, "replicate " + std::to_string(replicate) + " is not one of the grid's " + std::to_string(R));
      const auto [first, last] = plan.range(static_cast<std::size_t>(chunk));
      if (std::uint64_t(run) != std::uint64_t(cell) * R + std::uint64_t(replicate) || std::uint64_t(run) < first ||
          std::uint64_t(run) >= last)
        damaged(file_, where,
                "run " + std::to_string(run) + " of cell " + std::to_string(cell) + ", replicate " +
                    std::to_string(replicate) + " is not a run of chunk " + std::to_string(chunk) + " (runs " +
                    std::to_string(first) + " … " + std::to_string(last - 1) + ")");
      if (!known_status(status) || status == std::int64_t(RunStatus::Code::ok) ||
          status == std::int64_t(RunStatus::Code::not_run))
        damaged(file_, where, "status " + std::to_string(status) + " is not the code of a failed run (1 … 3)");
      RunRecord r;
      r.cell = static_cast<std::size_t>(cell);
      r.replicate = static_cast<long>(replicate);
      r.key = u(q.integer(4));
      r.status.code = static_cast<RunStatus::Code>(status);
      r.status.sample = static_cast<long>(q.integer(6));
      r.status.signal = q.text(7);
      r.status.plugin = q.text(8);
      r.status.message = q.text(9);
      failures[static_cast<std::size_t>(chunk)].push_back({std::uint64_t(run), std::move(r)});
    }
  }
  std::map<std::size_t, std::vector<std::pair<std::pair<std::size_t, long>, Trace>>> traces;
  {
    Statement q(db_, "SELECT chunk, cell, replicate, names, data FROM traces ORDER BY cell, replicate", file_);
    while (q.step()) {
      const std::string where =
          "table traces, row (cell " + std::to_string(q.integer(1)) + ", replicate " + std::to_string(q.integer(2)) + ")";
      const std::int64_t chunk = integer(q, 0, where, "chunk");
      const std::int64_t cell = integer(q, 1, where, "cell"), replicate = integer(q, 2, where, "replicate");
      check_chunk_index(chunk, where);
      if (cell < 0 || std::uint64_t(cell) >= identity_.cells || replicate < 0 || std::uint64_t(replicate) >= R ||
          (std::uint64_t(cell) * R + std::uint64_t(replicate)) / identity_.chunk_runs != std::uint64_t(chunk))
        damaged(file_, where, "not a run of chunk " + std::to_string(chunk) + " of a grid of " +
                                  std::to_string(identity_.cells) + " cell(s) × " + std::to_string(R) + " replicate(s)");
      Trace t;
      nlohmann::json names;
      try {
        names = nlohmann::json::parse(q.text(3));
      } catch (const nlohmann::json::exception&) {
      }
      if (!names.is_array() || !std::all_of(names.begin(), names.end(), [](const auto& n) { return n.is_string(); }))
        damaged(file_, where, "its names are not a JSON list of strings");
      t.names = names.get<std::vector<std::string>>();
      Reader in = q.reader(4, where + ", its data");
      const std::uint64_t samples = in.u64();
      for (std::size_t c = 0; c < t.names.size(); ++c) {
        std::vector<double> col(in.count("values"));
        if (col.size() != samples)
          damaged(file_, where, "column '" + t.names[c] + "' has " + std::to_string(col.size()) + " values for " +
                                    std::to_string(samples) + " samples");
        for (double& v : col) v = in.f64();
        t.columns.push_back(std::move(col));
      }
      if (!in.done()) damaged(file_, where, std::to_string(in.size()) + " bytes of its data are not a column");
      t.samples = static_cast<long>(samples);
      traces[static_cast<std::size_t>(chunk)].push_back(
          {{static_cast<std::size_t>(cell), static_cast<long>(replicate)}, std::move(t)});
    }
  }
  constexpr std::size_t record_bytes = 16 + 8 * Metrics::count;
  Statement q(db_, "SELECT chunk, first_run, runs, seconds, partials, records FROM chunks ORDER BY chunk", file_);
  while (q.step()) {
    const std::string where = "table chunks, row " + std::to_string(q.integer(0));
    const std::int64_t index = integer(q, 0, where, "chunk");
    check_chunk_index(index, where);
    ChunkResult chunk;
    chunk.index = static_cast<std::size_t>(index);
    const auto [first, last] = plan.range(chunk.index);
    if (integer(q, 1, where, "first_run") != i64(first))
      damaged(file_, where, "its first_run " + std::to_string(q.integer(1)) + " is not the plan's " + std::to_string(first));
    if (integer(q, 2, where, "runs") != i64(last - first))
      damaged(file_, where, "its runs " + std::to_string(q.integer(2)) + " are not the plan's " + std::to_string(last - first));
    chunk.seconds = q.real(3);
    // the cells of runs [first, last), in order, each with its share of them
    std::vector<CellPartial> expected_cells;
    for (std::uint64_t c = first / R; c * R < last; ++c)
      expected_cells.push_back(CellPartial{static_cast<std::size_t>(c), std::min(last, (c + 1) * R) - std::max(first, c * R), 0, {}});
    Reader p = q.reader(4, where + ", its partials");
    for (std::size_t k = 0; !p.done(); ++k) {
      CellPartial cp;
      cp.cell = static_cast<std::size_t>(p.u64());
      cp.runs = p.u64();
      cp.failed = p.u64();
      for (Moments& m : cp.metrics) {
        m.n = p.u64();
        m.mean = p.f64();
        m.m2 = p.f64();
      }
      if (k >= expected_cells.size() || cp.cell != expected_cells[k].cell || cp.runs != expected_cells[k].runs ||
          cp.failed > cp.runs ||
          std::any_of(cp.metrics.begin(), cp.metrics.end(), [&](const Moments& m) { return m.n > cp.runs; }))
        damaged(file_, where, "its partial " + std::to_string(k) + " (cell " + std::to_string(cp.cell) + ", " +
                                  std::to_string(cp.runs) + " runs, " + std::to_string(cp.failed) +
                                  " failed) is not one of the chunk's cells with its runs");
      chunk.cells.push_back(cp);
    }
    if (chunk.cells.size() != expected_cells.size())
      damaged(file_, where, "it has partials for " + std::to_string(chunk.cells.size()) + " of its " +
                                std::to_string(expected_cells.size()) + " cell(s)");
    auto& failed = failures[chunk.index];
    if (identity_.keep_runs) {
      if (q.type(5) != SQLITE_BLOB || std::size_t(q.bytes(5)) != (last - first) * record_bytes)
        damaged(file_, where, "its records are not " + std::to_string(last - first) + " records of " +
                                  std::to_string(record_bytes) + " bytes");
      Reader r = q.reader(5, where + ", its records");
      std::size_t f = 0;
      for (std::uint64_t i = first; i < last; ++i) {
        RunRecord rec;
        rec.cell = static_cast<std::size_t>(i / R);
        rec.replicate = static_cast<long>(i % R);
        rec.key = r.u64();
        const std::uint64_t code = r.u64();
        if (!known_status(i64(code)))
          damaged(file_, where + ", its record of run " + std::to_string(i),
                  "status " + std::to_string(code) + " is not a run status (" + status_codes() + ")");
        rec.status.code = static_cast<RunStatus::Code>(code);
        for (std::size_t m = 0; m < Metrics::count; ++m) rec.metrics[m] = r.f64();
        if (rec.status.failed()) {  // every failed run has its row in failures, with its message
          if (f >= failed.size() || failed[f].first != i || failed[f].second.status.code != rec.status.code)
            damaged(file_, where + ", its record of run " + std::to_string(i),
                    "a failed run without its row (run " + std::to_string(i) + ") in table failures");
          rec.status = failed[f++].second.status;
        }
        chunk.runs.push_back(std::move(rec));
      }
      if (f != failed.size())
        damaged(file_, "table failures, row " + std::to_string(failed[f].first),
                "run " + std::to_string(failed[f].first) + " did not fail in chunk " + std::to_string(chunk.index) +
                    "'s records");
      // the partials are the records folded (chunks.hpp): bit for bit
      const std::vector<CellPartial> folded = fold_runs(chunk.runs);
      for (std::size_t k = 0; k < folded.size(); ++k)
        if (!same_partial(folded[k], chunk.cells[k]))
          damaged(file_, where, "its partial of cell " + std::to_string(folded[k].cell) + " is not its records folded");
    } else {
      if (q.type(5) != SQLITE_NULL) damaged(file_, where, "it has per-run records, and the store has keep_runs = false");
      // the first failed run of each cell, if the cell has one
      std::size_t k = 0;
      for (auto& [run, rec] : failed) {
        while (k < chunk.cells.size() && chunk.cells[k].cell < rec.cell) ++k;
        if (k == chunk.cells.size() || chunk.cells[k].cell != rec.cell || chunk.cells[k].failed == 0 ||
            (!chunk.runs.empty() && chunk.runs.back().cell == rec.cell))
          damaged(file_, "table failures, row " + std::to_string(run),
                  "cell " + std::to_string(rec.cell) + " has no (other) failed run in chunk " + std::to_string(chunk.index));
        chunk.runs.push_back(std::move(rec));
      }
    }
    failures.erase(chunk.index);
    chunk.traces = std::move(traces[chunk.index]);
    traces.erase(chunk.index);
    each(std::move(chunk));
  }
  if (!failures.empty() && !failures.begin()->second.empty())
    damaged(file_, "table failures, row " + std::to_string(failures.begin()->second.front().first),
            "chunk " + std::to_string(failures.begin()->first) + " is not in table chunks");
  if (!traces.empty() && !traces.begin()->second.empty())
    damaged(file_, "table traces", "chunk " + std::to_string(traces.begin()->first) + " is not in table chunks");
}

}  // namespace delaylab
