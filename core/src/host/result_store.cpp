#include "result_store.hpp"
#include "parallel.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <sqlite3.h>

#include <algorithm>
#include <bit>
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

class Reader {
 public:
  Reader(const void* data, int size, const std::string& what)
      : p_(static_cast<const char*>(data)), end_(p_ + std::max(0, size)), what_(what) {}
  std::uint64_t u64() {
    if (end_ - p_ < 8) throw Error(what_ + ": a record is cut short (the store is damaged)");
    std::uint64_t v;
    std::memcpy(&v, p_, 8);
    p_ += 8;
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  bool done() const noexcept { return p_ == end_; }

 private:
  const char* p_;
  const char* end_;
  std::string what_;
};

class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const fs::path& file) : file_(file) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) fail(db);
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
  Reader reader(int i, const std::string& what) const {
    return Reader(sqlite3_column_blob(s_, i), sqlite3_column_bytes(s_, i), what);
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail(sqlite3_db_handle(s_));
    return *this;
  }
  [[noreturn]] void fail(sqlite3* db) const {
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

sqlite3* open_db(const fs::path& file, int flags) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(file.c_str(), &db, flags, nullptr);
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
                                const ShardSpec& shard) {
  if (fs::exists(fs::symlink_status(file))) throw Error(file.string() + ": result store exists already");
  ResultStore s;
  s.file_ = file;
  s.db_ = open_db(file, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  // 64 kB pages: a chunk's records (about 140 kB with keep_runs) in a few pages, not 35 writes
  exec(s.db_, "PRAGMA page_size = 65536; PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;", file);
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
  s.db_ = open_db(file, writable ? SQLITE_OPEN_READWRITE : SQLITE_OPEN_READONLY);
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

void ResultStore::read_meta() {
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
  try {
    identity_.tool = get("tool");
    identity_.plugin_abi = static_cast<std::uint32_t>(std::stoul(get("plugin_abi")));
    identity_.hash = get("identity");
    identity_.plugins = nlohmann::json::parse(get("plugins"));
    identity_.cells = std::stoull(get("cells"));
    identity_.replicates = std::stol(get("replicates"));
    identity_.chunk_runs = std::stoull(get("chunk_runs"));
    identity_.chunks = std::stoull(get("chunks"));
    identity_.keep_runs = get("keep_runs") == "1";
    const std::string shard = get("shard");
    const auto slash = shard.find('/');
    shard_.index = std::stoull(shard.substr(0, slash));
    shard_.count = std::stoull(shard.substr(slash + 1));
    origin_.experiment = nlohmann::json::parse(get("experiment"));
    origin_.experiment_file = get("experiment_file");
    origin_.source = get("source");
    origin_.overrides = nlohmann::json::parse(get("overrides")).get<std::vector<std::string>>();
    origin_.reduced = get("reduced") == "1";
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(file_.string() + ": a damaged result store (its meta table: " + e.what() + ")");
  }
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
  if (have.hash == expected.hash) return "";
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

std::vector<std::size_t> ResultStore::chunks() const {
  std::vector<std::size_t> out;
  Statement q(db_, "SELECT chunk FROM chunks ORDER BY chunk", file_);
  while (q.step()) out.push_back(static_cast<std::size_t>(q.integer(0)));
  return out;
}

void ResultStore::load(GridAccumulator& acc) const {
  load([&acc](ChunkResult&& c) { acc.add(std::move(c)); });
}

void ResultStore::load(const std::function<void(ChunkResult&&)>& each) const {
  const std::string what = file_.string();
  const std::uint64_t R = static_cast<std::uint64_t>(identity_.replicates);
  // failures and traces by chunk, read once
  std::map<std::size_t, std::vector<RunRecord>> failures;
  {
    Statement q(db_, "SELECT chunk, cell, replicate, key, status, sample, signal, plugin, message FROM failures ORDER BY run", file_);
    while (q.step()) {
      RunRecord r;
      r.cell = static_cast<std::size_t>(q.integer(1));
      r.replicate = static_cast<long>(q.integer(2));
      r.key = u(q.integer(3));
      r.status.code = static_cast<RunStatus::Code>(q.integer(4));
      r.status.sample = static_cast<long>(q.integer(5));
      r.status.signal = q.text(6);
      r.status.plugin = q.text(7);
      r.status.message = q.text(8);
      failures[static_cast<std::size_t>(q.integer(0))].push_back(std::move(r));
    }
  }
  std::map<std::size_t, std::vector<std::pair<std::pair<std::size_t, long>, Trace>>> traces;
  {
    Statement q(db_, "SELECT chunk, cell, replicate, names, data FROM traces ORDER BY cell, replicate", file_);
    while (q.step()) {
      Trace t;
      t.names = nlohmann::json::parse(q.text(3)).get<std::vector<std::string>>();
      Reader in = q.reader(4, what);
      t.samples = static_cast<long>(in.u64());
      for (std::size_t c = 0; c < t.names.size(); ++c) {
        std::vector<double> col(static_cast<std::size_t>(in.u64()));
        for (double& v : col) v = in.f64();
        t.columns.push_back(std::move(col));
      }
      traces[static_cast<std::size_t>(q.integer(0))].push_back(
          {{static_cast<std::size_t>(q.integer(1)), static_cast<long>(q.integer(2))}, std::move(t)});
    }
  }
  Statement q(db_, "SELECT chunk, first_run, seconds, partials, records FROM chunks ORDER BY chunk", file_);
  while (q.step()) {
    ChunkResult chunk;
    chunk.index = static_cast<std::size_t>(q.integer(0));
    chunk.seconds = q.real(2);
    Reader p = q.reader(3, what);
    while (!p.done()) {
      CellPartial cp;
      cp.cell = static_cast<std::size_t>(p.u64());
      cp.runs = p.u64();
      cp.failed = p.u64();
      for (Moments& m : cp.metrics) {
        m.n = p.u64();
        m.mean = p.f64();
        m.m2 = p.f64();
      }
      chunk.cells.push_back(cp);
    }
    auto& failed = failures[chunk.index];
    if (identity_.keep_runs) {
      const std::uint64_t first = u(q.integer(1));
      Reader r = q.reader(4, what);
      std::size_t f = 0;
      for (std::uint64_t i = first; !r.done(); ++i) {
        RunRecord rec;
        rec.cell = static_cast<std::size_t>(i / R);
        rec.replicate = static_cast<long>(i % R);
        rec.key = r.u64();
        rec.status.code = static_cast<RunStatus::Code>(r.u64());
        for (std::size_t m = 0; m < Metrics::count; ++m) rec.metrics[m] = r.f64();
        if (rec.status.failed() && f < failed.size()) rec.status = failed[f++].status;  // in run order, as written
        chunk.runs.push_back(std::move(rec));
      }
    } else {
      chunk.runs = std::move(failed);
    }
    chunk.traces = std::move(traces[chunk.index]);
    each(std::move(chunk));
  }
}

}  // namespace delaylab
