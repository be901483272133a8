#include "detail.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace delaylab::reports {

PlotError::PlotError(const std::string& plot_name, const std::string& problem)
    : std::runtime_error("plot '" + plot_name + "': " + problem), plot_name_(plot_name) {}

namespace {

// 10^k as the nearest double (division by an exact power keeps 10^-3 = 0.001).
double pow10(int k) {
  return k >= 0 ? std::pow(10.0, k) : 1.0 / std::pow(10.0, -k);
}

// k · m · 10^e as the double nearest that decimal.
double decimal(long long k, int m, int e) {
  const double km = static_cast<double>(k * m);
  return e >= 0 ? km * pow10(e) : km / pow10(-e);
}

constexpr double eps = 1e-9;

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (lo > hi) std::swap(lo, hi);
  if (lo == hi) return {lo};
  if (!std::isfinite(hi - lo)) return {lo, hi};
  const int target = std::max(2, target_count);
  const double raw = (hi - lo) / (target - 1);
  const int e0 = static_cast<int>(std::floor(std::log10(raw)));
  int best_m = 1, best_e = e0;
  long long best_first = 0, best_last = -1;
  double best_score = std::numeric_limits<double>::infinity();
  for (int e = e0 - 1; e <= e0 + 2; ++e) {
    for (int m : {1, 2, 5}) {
      const double step = m * pow10(e);
      // Tick indices must fit a long long; beyond ~1e15 steps from zero the
      // ticks are not representable as distinct doubles anyway.
      if (std::max(std::abs(lo), std::abs(hi)) / step > 1e15) continue;
      const auto first = static_cast<long long>(std::ceil(lo / step - eps));
      const auto last = static_cast<long long>(std::floor(hi / step + eps));
      const double count = static_cast<double>(last - first + 1);
      // Fewer than two ticks say nothing about the scale.
      const double score = std::abs(count - target) + (count < 2 ? 100.0 : 0.0);
      // Ties go to the larger step (fewer, rounder ticks): steps grow in this loop.
      if (score <= best_score) {
        best_score = score;
        best_m = m;
        best_e = e;
        best_first = first;
        best_last = last;
      }
    }
  }
  if (!std::isfinite(best_score)) return {lo, hi};  // a span too small for its magnitude
  std::vector<double> ticks;
  for (long long k = best_first; k <= best_last; ++k) ticks.push_back(decimal(k, best_m, best_e));
  return ticks;
}

std::vector<double> log_ticks(double lo, double hi) {
  if (!(lo > 0.0) || !std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (lo > hi) std::swap(lo, hi);
  const int kmin = static_cast<int>(std::ceil(std::log10(lo) - eps));
  const int kmax = static_cast<int>(std::floor(std::log10(hi) + eps));
  if (kmax < kmin) return {};
  const int stride = std::max(1, (kmax - kmin + 10) / 10);  // ceil(count / 10)
  std::vector<double> ticks;
  for (int k = kmin; k <= kmax; ++k)
    if (((k % stride) + stride) % stride == 0) ticks.push_back(pow10(k));
  return ticks;
}

std::vector<double> log_minor_ticks(double lo, double hi) {
  if (!(lo > 0.0) || !std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (lo > hi) std::swap(lo, hi);
  const int kmin = static_cast<int>(std::floor(std::log10(lo)));
  const int kmax = static_cast<int>(std::floor(std::log10(hi)));
  std::vector<double> ticks;
  for (int k = kmin; k <= kmax; ++k)
    for (int m = 2; m <= 9; ++m) {
      const double v = decimal(m, 1, k);
      if (v >= lo * (1 - eps) && v <= hi * (1 + eps)) ticks.push_back(v);
    }
  return ticks;
}

namespace detail {

namespace {

std::string with_minus(std::string s) {
  if (!s.empty() && s.front() == '-') s.replace(0, 1, "\u2212");
  return s;
}

std::string printf_g(double v, int significant) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", std::max(1, significant), v);
  return buf;
}

}  // namespace

std::string num(double v) { return printf_g(v, 6); }

std::string format_value(double v, int significant) {
  if (std::isnan(v)) return "NaN";
  if (v == 0.0) return "0";
  return with_minus(printf_g(v, significant));
}

std::vector<std::string> format_ticks(const std::vector<double>& ticks) {
  std::vector<std::string> labels;
  if (ticks.empty()) return labels;
  double max_abs = 0.0;
  for (double t : ticks) max_abs = std::max(max_abs, std::abs(t));
  double step = ticks.size() >= 2 ? std::abs(ticks[1] - ticks[0]) : max_abs;
  if (!(step > 0.0)) step = 1.0;
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-6)));
  const bool scientific = max_abs >= 1e6 || decimals > 4;
  const int significant =
      max_abs > 0.0
          ? std::max(1, static_cast<int>(std::floor(std::log10(max_abs) + 1e-9) - std::floor(std::log10(step) + 1e-9)) + 1)
          : 1;
  for (double t : ticks) {
    if (std::abs(t) < step * 1e-6) {
      labels.emplace_back("0");
      continue;
    }
    char buf[64];
    if (scientific)
      std::snprintf(buf, sizeof buf, "%.*g", significant, t);
    else
      std::snprintf(buf, sizeof buf, "%.*f", decimals, t);
    labels.push_back(with_minus(buf));
  }
  return labels;
}

namespace {
std::string power_of_ten(int k) {
  static const char* const superscript[] = {"\u2070", "\u00B9", "\u00B2", "\u00B3", "\u2074",
                                            "\u2075", "\u2076", "\u2077", "\u2078", "\u2079"};
  std::string s = "10";
  if (k < 0) s += "\u207B";
  for (char c : std::to_string(std::abs(k))) s += superscript[c - '0'];
  return s;
}
}  // namespace

std::vector<std::string> format_decades(const std::vector<double>& ticks) {
  // each tick as m · 10^k, m in [1, 10): decades have m = 1, a log axis's ends any m
  std::vector<int> exps;
  std::vector<double> mantissas;
  bool plain = true;
  for (double d : ticks) {
    int k = static_cast<int>(std::floor(std::log10(d) + eps));
    double m = d / pow10(k);
    if (std::abs(m - std::round(m)) < 1e-6) m = std::round(m);
    exps.push_back(k);
    mantissas.push_back(m);
    // plain decimals while they stay short: 0.001 … 10000, an end down to 0.00048
    plain = plain && k >= (m == 1.0 ? -3 : -4) && k <= 4;
  }
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < exps.size(); ++i) {
    const int k = exps[i];
    const double m = mantissas[i];
    if (plain) {
      labels.push_back(m == 1.0 ? [&] {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.*f", std::max(0, -k), pow10(k));
        return std::string(buf);
      }()
                                : format_value(ticks[i], 2));
      continue;
    }
    labels.push_back(m == 1.0 ? power_of_ten(k) : format_value(m, 2) + "\u00D7" + power_of_ten(k));
  }
  return labels;
}

AxisTicks axis_ticks(double lo, double hi, bool log, int target_count) {
  AxisTicks t;
  if (log) {
    // The ends are labelled too, unless a tick is near: a log axis's range
    // is otherwise read by counting decades from the nearest label.
    auto with_ends = [lo, hi](std::vector<double> major) {
      const double span = std::log10(hi / lo);
      for (double end : {lo, hi}) {
        double nearest = std::numeric_limits<double>::infinity();
        for (double m : major) nearest = std::min(nearest, std::abs(std::log10(m / end)));
        if (nearest >= 0.08 * span) major.push_back(end);
      }
      std::sort(major.begin(), major.end());
      return major;
    };
    t.major = log_ticks(lo, hi);
    if (t.major.size() >= 2) {
      if (std::log10(hi / lo) <= 8.0 && t.major.size() <= 8) t.minor = log_minor_ticks(lo, hi);
      t.major = with_ends(t.major);
      t.labels = format_decades(t.major);
      return t;
    }
    // Less than two decades in view: 1, 2, 5 × 10^k, else every m × 10^k,
    // else round numbers; the other m × 10^k are minor ticks.
    const auto all = log_minor_ticks(lo, hi);  // m = 2..9
    std::vector<double> candidates = log_ticks(lo, hi);
    for (double m : all) candidates.push_back(m);
    std::sort(candidates.begin(), candidates.end());
    auto mantissa = [](double v) { return static_cast<int>(std::lround(v / pow10(static_cast<int>(std::floor(std::log10(v) + eps))))); };
    std::vector<double> major;
    for (double v : candidates)
      if (int m = mantissa(v); m == 1 || m == 2 || m == 5) major.push_back(v);
    if (major.size() < 2) major = candidates;
    if (major.size() < 2) {
      major = nice_ticks(lo, hi, target_count);
      std::erase_if(major, [](double v) { return v <= 0.0; });
    }
    for (double m : candidates)
      if (!std::binary_search(major.begin(), major.end(), m)) t.minor.push_back(m);
    t.major = with_ends(major);
    t.labels.clear();
    for (double v : t.major) t.labels.push_back(format_value(v, std::binary_search(major.begin(), major.end(), v) ? 6 : 3));
    return t;
  }
  t.major = nice_ticks(lo, hi, target_count);
  t.labels = format_ticks(t.major);
  return t;
}

}  // namespace detail

}  // namespace delaylab::reports
