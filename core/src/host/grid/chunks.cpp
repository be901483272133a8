#include "chunks.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace delaylab {

namespace {
// The mean of values one of which is ±∞ (a run whose sums overflowed,
// metrics.hpp) is that ∞, not the mean of the others; +∞ and −∞ together
// have none (NaN). Their spread is then ∞.
double infinite_mean(double a, double b) noexcept {
  if (std::isfinite(a)) return b;
  if (std::isfinite(b) || a == b) return a;
  return std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

void Moments::add(double x) noexcept {
  ++n;
  if (!std::isfinite(x) || !std::isfinite(mean)) {
    mean = infinite_mean(mean, x);
    m2 = std::numeric_limits<double>::infinity();
    return;
  }
  const double delta = x - mean;
  mean += delta / double(n);
  m2 += delta * (x - mean);
}

Moments Moments::combine(const Moments& a, const Moments& b) noexcept {
  if (a.n == 0) return b;
  if (b.n == 0) return a;
  Moments out;
  out.n = a.n + b.n;
  if (!std::isfinite(a.mean) || !std::isfinite(b.mean)) {
    out.mean = infinite_mean(a.mean, b.mean);
    out.m2 = std::numeric_limits<double>::infinity();
    return out;
  }
  const double delta = b.mean - a.mean;
  const double nb_over_n = double(b.n) / double(out.n);
  out.mean = a.mean + delta * nb_over_n;
  out.m2 = a.m2 + b.m2 + delta * delta * double(a.n) * nb_over_n;
  return out;
}

ChunkPlan::ChunkPlan(std::size_t cells, long replicates, std::size_t runs_per_chunk)
    : cells_(cells), chunk_runs_(std::max<std::size_t>(1, runs_per_chunk)), replicates_(replicates) {
  total_ = std::uint64_t(cells) * std::uint64_t(replicates);
  count_ = static_cast<std::size_t>((total_ + chunk_runs_ - 1) / chunk_runs_);
}

std::pair<std::uint64_t, std::uint64_t> ChunkPlan::range(std::size_t k) const noexcept {
  const std::uint64_t first = std::uint64_t(k) * chunk_runs_;
  return {first, std::min<std::uint64_t>(total_, first + chunk_runs_)};
}

std::vector<std::size_t> ChunkPlan::shard(std::size_t k, std::size_t n) const {
  std::vector<std::size_t> out;
  for (std::size_t c = k; c < count_; c += n) out.push_back(c);
  return out;
}

std::size_t chunk_runs(long samples) noexcept {
  const long per = 1000000 / std::max(1L, samples);
  return static_cast<std::size_t>(std::clamp(per, 1L, 1024L));
}

std::vector<CellPartial> fold_runs(const std::vector<RunRecord>& records) {
  std::vector<CellPartial> out;
  for (const RunRecord& r : records) {
    if (out.empty() || out.back().cell != r.cell) out.push_back(CellPartial{r.cell, 0, 0, {}});
    CellPartial& p = out.back();
    ++p.runs;
    p.failed += r.status.failed();
    if (!r.status.ok()) continue;
    for (std::size_t m = 0; m < Metrics::count; ++m)
      if (!std::isnan(r.metrics[m])) p.metrics[m].add(r.metrics[m]);  // ±∞ included: an overflow is not left out
  }
  return out;
}

GridAccumulator::GridAccumulator(const ChunkPlan& plan, bool keep_runs)
    : plan_(plan), keep_runs_(keep_runs), done_(plan.count(), 0), totals_(plan.cells()), failure_seen_(plan.cells(), 0) {
  if (keep_runs_) runs_.resize(static_cast<std::size_t>(plan.total_runs()));
}

void GridAccumulator::add(ChunkResult chunk) {
  if (chunk.index >= plan_.count())
    throw Error("chunk " + std::to_string(chunk.index) + " is beyond the grid's " + std::to_string(plan_.count()) +
                " chunks");
  if (done_[chunk.index]) throw Error("chunk " + std::to_string(chunk.index) + " was added twice");
  done_[chunk.index] = 1;
  ++added_;
  seconds_ += chunk.seconds;
  for (auto& [at, trace] : chunk.traces) traces_[at] = std::move(trace);
  chunk.traces.clear();
  if (keep_runs_) {  // records are placed now; only the moments wait for the chunks before
    const std::uint64_t first = plan_.range(chunk.index).first;
    for (std::size_t i = 0; i < chunk.runs.size(); ++i) runs_[static_cast<std::size_t>(first + i)] = chunk.runs[i];
    std::erase_if(chunk.runs, [](const RunRecord& r) { return !r.status.failed(); });  // what fold() still reads
  }
  if (chunk.index != next_) {
    early_.emplace(chunk.index, std::move(chunk));
    return;
  }
  fold(chunk);
  ++next_;
  for (auto it = early_.begin(); it != early_.end() && it->first == next_; it = early_.erase(it), ++next_) fold(it->second);
}

void GridAccumulator::fold(const ChunkResult& chunk) {
  for (const CellPartial& p : chunk.cells) {
    CellTotal& t = totals_[p.cell];
    t.runs += p.runs;
    t.failed += p.failed;
    for (std::size_t m = 0; m < Metrics::count; ++m) t.metrics[m] = Moments::combine(t.metrics[m], p.metrics[m]);
  }
  for (const RunRecord& r : chunk.runs) {
    if (!r.status.failed()) continue;
    if (!keep_runs_) {
      if (failure_seen_[r.cell]) continue;
      failure_seen_[r.cell] = 1;
    }
    failures_.push_back(r);
  }
}

namespace {

struct Out {
  std::string bytes;
  void u64(std::uint64_t v) { bytes.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void str(const std::string& s) {
    u64(s.size());
    bytes += s;
  }
};

struct In {
  const std::string& bytes;
  std::size_t at = 0;
  void need(std::size_t n) const {
    if (bytes.size() - at < n) throw Error("a chunk's result is cut short (" + std::to_string(bytes.size()) + " bytes)");
  }
  std::uint64_t u64() {
    need(8);
    std::uint64_t v;
    std::memcpy(&v, bytes.data() + at, 8);
    at += 8;
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  std::string str() {
    const std::uint64_t n = u64();
    need(n);
    std::string s = bytes.substr(at, n);
    at += n;
    return s;
  }
};

}  // namespace

std::string encode_chunk(const ChunkResult& chunk) {
  Out o;
  o.u64(chunk.index);
  o.f64(chunk.seconds);
  o.u64(chunk.cells.size());
  for (const CellPartial& p : chunk.cells) {
    o.u64(p.cell);
    o.u64(p.runs);
    o.u64(p.failed);
    for (const Moments& m : p.metrics) {
      o.u64(m.n);
      o.f64(m.mean);
      o.f64(m.m2);
    }
  }
  o.u64(chunk.runs.size());
  for (const RunRecord& r : chunk.runs) {
    o.u64(r.cell);
    o.u64(static_cast<std::uint64_t>(r.replicate));
    o.u64(r.key);
    o.u64(static_cast<std::uint64_t>(r.status.code));
    o.u64(static_cast<std::uint64_t>(r.status.sample));
    o.str(r.status.signal);
    o.str(r.status.plugin);
    o.str(r.status.message);
    for (std::size_t m = 0; m < Metrics::count; ++m) o.f64(r.metrics[m]);
  }
  o.u64(chunk.traces.size());
  for (const auto& [at, t] : chunk.traces) {
    o.u64(at.first);
    o.u64(static_cast<std::uint64_t>(at.second));
    o.u64(static_cast<std::uint64_t>(t.samples));
    o.u64(t.names.size());
    for (const auto& n : t.names) o.str(n);
    o.u64(t.columns.size());
    for (const auto& col : t.columns) {
      o.u64(col.size());
      for (const double v : col) o.f64(v);
    }
  }
  return std::move(o.bytes);
}

ChunkResult decode_chunk(const std::string& bytes) {
  In in{bytes};
  ChunkResult c;
  c.index = static_cast<std::size_t>(in.u64());
  c.seconds = in.f64();
  c.cells.resize(static_cast<std::size_t>(in.u64()));
  for (CellPartial& p : c.cells) {
    p.cell = static_cast<std::size_t>(in.u64());
    p.runs = in.u64();
    p.failed = in.u64();
    for (Moments& m : p.metrics) {
      m.n = in.u64();
      m.mean = in.f64();
      m.m2 = in.f64();
    }
  }
  c.runs.resize(static_cast<std::size_t>(in.u64()));
  for (RunRecord& r : c.runs) {
    r.cell = static_cast<std::size_t>(in.u64());
    r.replicate = static_cast<long>(in.u64());
    r.key = in.u64();
    r.status.code = static_cast<RunStatus::Code>(in.u64());
    r.status.sample = static_cast<long>(in.u64());
    r.status.signal = in.str();
    r.status.plugin = in.str();
    r.status.message = in.str();
    for (std::size_t m = 0; m < Metrics::count; ++m) r.metrics[m] = in.f64();
  }
  c.traces.resize(static_cast<std::size_t>(in.u64()));
  for (auto& [at, t] : c.traces) {
    at.first = static_cast<std::size_t>(in.u64());
    at.second = static_cast<long>(in.u64());
    t.samples = static_cast<long>(in.u64());
    t.names.resize(static_cast<std::size_t>(in.u64()));
    for (auto& n : t.names) n = in.str();
    t.columns.resize(static_cast<std::size_t>(in.u64()));
    for (auto& col : t.columns) {
      col.resize(static_cast<std::size_t>(in.u64()));
      for (double& v : col) v = in.f64();
    }
  }
  if (in.at != bytes.size()) throw Error("a chunk's result has " + std::to_string(bytes.size() - in.at) + " bytes too many");
  return c;
}

}  // namespace delaylab
