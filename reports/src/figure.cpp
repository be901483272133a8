#include "detail.hpp"
#include "figure_parts.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace delaylab::reports {

cv::Point2d PlotArea::to_pixel(double x, double y) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto t = [nan](double v, bool log) { return log ? (v > 0.0 ? std::log10(v) : nan) : v; };
  const double fx = (t(x, log_x) - t(x0, log_x)) / (t(x1, log_x) - t(x0, log_x));
  const double fy = (t(y, log_y) - t(y0, log_y)) / (t(y1, log_y) - t(y0, log_y));
  return {rect.x + fx * (rect.width - 1), rect.y + (rect.height - 1) - fy * (rect.height - 1)};
}

namespace {

using detail::as_drawn;
using detail::AxisTicks;
using detail::corner_box;
using detail::draw_legend;
using detail::draw_missing_marks;
using detail::free_place;
using detail::legend_entries;
using detail::legend_size;
using detail::Canvas;
using detail::LegendEntry;
using detail::line_gap;
using detail::line_height;
using detail::legend_gap;
using detail::legend_inset;
using detail::note_font;
using detail::series_color;
using detail::Font;
using detail::HAlign;
using detail::Text;
using detail::VAlign;
using detail::Weight;

using detail::label_font;
using detail::tick_font;
using detail::title_font;
// Type sizes in pixels; the others are shared with the heat map (detail.hpp).
const Font axes_title_font{17, Weight::bold};

constexpr int tick_len = 5;
constexpr int tick_gap = 5;   // tick mark to tick label
constexpr int label_gap = 9;  // tick labels to axis label
constexpr int right_margin = 34;
constexpr int outer = 14;     // image edge to the outermost text

std::string subplot_name(std::size_t i, const Axes& ax) {
  std::string s = "subplot " + std::to_string(i + 1);
  if (!ax.title.empty()) s += " ('" + ax.title + "')";
  return s;
}

std::string series_name(std::size_t k, const Series& s) {
  return s.label.empty() ? "series #" + std::to_string(k + 1) : "series '" + s.label + "'";
}

struct Extent {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  void add(const Extent& e) {
    add(e.lo);
    add(e.hi);
  }
  [[nodiscard]] bool empty() const { return lo > hi; }
};

void check_range(const std::string& name, const std::string& where, const char* axis, const Range& r, bool log) {
  if (!std::isfinite(r.first) || !std::isfinite(r.second) || !(r.first < r.second))
    throw PlotError(name, where + ": " + axis + " range [" + detail::num(r.first) + ", " + detail::num(r.second) +
                              "] must be finite with lower < upper");
  if (log && !(r.first > 0.0))
    throw PlotError(name, where + ": log " + axis + " range needs positive limits, got [" + detail::num(r.first) +
                              ", " + detail::num(r.second) + "]");
}

void check_log(const std::string& name, const char* axis, const std::vector<double>& v, const char* what,
               std::size_t k, const Series& s, std::size_t i, const Axes& ax) {
  for (std::size_t j = 0; j < v.size(); ++j)
    if (std::isfinite(v[j]) && !(v[j] > 0.0))
      throw PlotError(name, std::string("log ") + axis + " axis needs positive values, got " + detail::num(v[j]) +
                                " at index " + std::to_string(j) + " of " + what + series_name(k, s) + " in " +
                                subplot_name(i, ax));
}

void validate(const Figure& fig) {
  const std::string& name = fig.name;
  if (fig.subplots.empty()) throw PlotError(name, "no subplots to draw");
  if (fig.width_px < 300 || fig.subplot_height_px < 120)
    throw PlotError(name, "figure too small: " + std::to_string(fig.width_px) + " px wide, " +
                              std::to_string(fig.subplot_height_px) +
                              " px per subplot (at least 300 wide and 120 per subplot)");
  for (std::size_t i = 0; i < fig.subplots.size(); ++i) {
    const Axes& ax = fig.subplots[i];
    const std::string where = subplot_name(i, ax);
    if (ax.series.empty()) throw PlotError(name, where + ": no data (no series)");
    if (ax.x_range) check_range(name, where, "x", *ax.x_range, ax.log_x);
    if (ax.y_range) check_range(name, where, "y", *ax.y_range, ax.log_y);
    if (fig.share_x && ax.log_x != fig.subplots.front().log_x)
      throw PlotError(name, where + ": share_x needs every subplot to have the same log_x");
    if (fig.share_y && ax.log_y != fig.subplots.front().log_y)
      throw PlotError(name, where + ": share_y needs every subplot to have the same log_y");
    for (std::size_t k = 0; k < ax.series.size(); ++k) {
      const Series& s = ax.series[k];
      const std::string who = series_name(k, s) + " in " + where;
      if (s.x.size() != s.y.size())
        throw PlotError(name, who + ": x has " + std::to_string(s.x.size()) + " values but y has " +
                                  std::to_string(s.y.size()));
      if (s.x.empty()) throw PlotError(name, who + ": no data");
      const bool band = !s.band_lo.empty() || !s.band_hi.empty();
      if (band && (s.band_lo.size() != s.x.size() || s.band_hi.size() != s.x.size()))
        throw PlotError(name, who + ": band_lo and band_hi need " + std::to_string(s.x.size()) +
                                  " values each (as x), got " + std::to_string(s.band_lo.size()) + " and " +
                                  std::to_string(s.band_hi.size()));
      if (!(s.width > 0.0) || !std::isfinite(s.width))
        throw PlotError(name, who + ": line width must be positive, got " + detail::num(s.width));
      if (band && !(s.band_alpha > 0.0 && s.band_alpha <= 1.0))
        throw PlotError(name, who + ": band_alpha must be in (0, 1], got " + detail::num(s.band_alpha));
      bool any = false;
      for (std::size_t j = 0; j < s.x.size() && !any; ++j) any = std::isfinite(s.x[j]) && std::isfinite(s.y[j]);
      if (!any) throw PlotError(name, who + ": no finite points (all " + std::to_string(s.x.size()) + " are NaN or infinite)");
      if (ax.log_x) check_log(name, "x", s.x, "", k, s, i, ax);
      if (ax.log_y) {
        check_log(name, "y", s.y, "", k, s, i, ax);
        check_log(name, "y", s.band_lo, "the band of ", k, s, i, ax);
        check_log(name, "y", s.band_hi, "the band of ", k, s, i, ax);
      }
    }
  }
}

Extent x_extent(const Axes& ax) {
  Extent e;
  for (const Series& s : ax.series)
    for (std::size_t j = 0; j < s.x.size(); ++j)
      if (std::isfinite(s.y[j]) || s.mark_missing ||  // a point marked on the axis is in view
          (!s.band_lo.empty() && std::isfinite(s.band_lo[j]) && std::isfinite(s.band_hi[j])))
        e.add(s.x[j]);
  return e;
}

Extent y_extent(const Axes& ax, const Range& xr) {
  Extent e;
  const double lo = std::min(xr.first, xr.second), hi = std::max(xr.first, xr.second);
  for (const Series& s : ax.series)
    for (std::size_t j = 0; j < s.x.size(); ++j) {
      if (!(s.x[j] >= lo && s.x[j] <= hi)) continue;  // only what is in view
      e.add(s.y[j]);
      if (!s.band_lo.empty()) {
        e.add(s.band_lo[j]);
        e.add(s.band_hi[j]);
      }
    }
  return e;
}

// Limits from a data extent: padded by pad × span each side (in log10 units on
// a log axis); a zero span is widened. Unpadded, the limits are the extent's
// own values: 10^log10(0.2) is 0.20000000000000004, which would leave the
// point at 0.2 outside its own axis (and out of the y range taken in view).
Range limits(Extent e, bool log, double pad) {
  if (e.empty()) return log ? Range{1.0, 10.0} : Range{0.0, 1.0};
  double lo = log ? std::log10(e.lo) : e.lo;
  double hi = log ? std::log10(e.hi) : e.hi;
  const bool zero_span = hi - lo <= 1e-12 * std::max(1.0, std::abs(hi));
  if (pad == 0.0 && !zero_span) return Range{e.lo, e.hi};
  if (zero_span) {
    const double w = log ? 0.5 : std::max(std::abs(lo) * 0.1, 0.5);
    lo -= w;
    hi += w;
  } else {
    const double p = (hi - lo) * pad;
    lo -= p;
    hi += p;
  }
  return log ? Range{std::pow(10.0, lo), std::pow(10.0, hi)} : Range{lo, hi};
}

// Everything render() needs to know about where things go.
struct Geometry {
  int width = 0, height = 0;
  int title_band = 0;
  detail::FittedText title;
  std::vector<PlotArea> areas;
  std::vector<cv::Rect> panels;
  std::vector<AxisTicks> xt, yt;
  std::vector<bool> x_labels_shown;  // tick labels under this subplot
  std::vector<detail::FittedText> x_label, y_label, axes_title;
  int y_label_x = 0;                 // left edge of the rotated y labels' band
  int legend_column = 0;             // width kept right of the plot areas for legends outside them
};

int max_width(const Text& text, const std::vector<std::string>& labels, const Font& f) {
  int w = 0;
  for (const auto& l : labels) w = std::max(w, text.width(l, f));
  return w;
}

// Ticks whose labels do not collide: fewer ticks until they fit.
AxisTicks fitting_x_ticks(const Text& text, double lo, double hi, bool log, int px) {
  int target = std::clamp(px / 110, 3, 10);
  for (;; --target) {
    AxisTicks t = detail::axis_ticks(lo, hi, log, target);
    if (target <= 2 || t.major.size() < 2) return t;
    const PlotArea a{{0, 0, px, 10}, lo, hi, 0, 1, log, false};
    double spacing = std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < t.major.size(); ++i)
      spacing = std::min(spacing, a.to_pixel(t.major[i], 0).x - a.to_pixel(t.major[i - 1], 0).x);
    if (spacing >= max_width(text, t.labels, tick_font) + 14) return t;
  }
}

AxisTicks fitting_y_ticks(double lo, double hi, bool log, int px) {
  int target = std::clamp(px / 55, 3, 8);
  for (;; --target) {
    AxisTicks t = detail::axis_ticks(lo, hi, log, target);
    if (target <= 2 || t.major.size() < 2) return t;
    const PlotArea a{{0, 0, 10, px}, 0, 1, lo, hi, false, log};
    double spacing = std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < t.major.size(); ++i)
      spacing = std::min(spacing, a.to_pixel(0, t.major[i - 1]).y - a.to_pixel(0, t.major[i]).y);
    if (spacing >= 2.2 * Text::cap_height(tick_font)) return t;
  }
}

// fig must have passed validate(). x_label_lines: the lines each subplot's x
// label takes (1 until a first pass finds that one needs 2).
Geometry compute(const Figure& fig, const Text& text, int legend_column, const std::vector<int>& x_label_lines) {
  const std::size_t n = fig.subplots.size();
  Geometry g;
  g.width = fig.width_px;
  g.legend_column = legend_column;
  g.title = detail::fit_text(text, fig.title, title_font, fig.width_px - 2 * outer, 2);
  g.title_band = fig.title.empty() ? 10 : outer + detail::fitted_height(g.title, line_gap) + 12;
  g.height = g.title_band + static_cast<int>(n) * fig.subplot_height_px;

  // x limits.
  std::vector<Range> xr(n);
  if (fig.share_x) {
    std::optional<Range> fixed;
    Extent all;
    for (const Axes& ax : fig.subplots) {
      if (!fixed && ax.x_range) fixed = ax.x_range;
      all.add(x_extent(ax));
    }
    const Range r = fixed ? *fixed : limits(all, fig.subplots.front().log_x, 0.0);
    std::fill(xr.begin(), xr.end(), r);
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      const Axes& ax = fig.subplots[i];
      xr[i] = ax.x_range ? *ax.x_range : limits(x_extent(ax), ax.log_x, 0.0);
    }
  }
  std::vector<Range> yr(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Axes& ax = fig.subplots[i];
    yr[i] = ax.y_range ? *ax.y_range : limits(y_extent(ax, xr[i]), ax.log_y, 0.05);
  }
  if (fig.share_y) {  // the union of what every subplot without a fixed range shows
    Extent all;
    for (std::size_t i = 0; i < n; ++i)
      if (!fig.subplots[i].y_range) all.add(y_extent(fig.subplots[i], xr[i]));
    const Range shared = limits(all, fig.subplots.front().log_y, 0.05);
    for (std::size_t i = 0; i < n; ++i)
      if (!fig.subplots[i].y_range) yr[i] = shared;
  }

  // Vertical: equal plot heights; each subplot has its title above and its
  // tick labels (and x label) below.
  std::string shared_label;
  for (auto it = fig.subplots.rbegin(); it != fig.subplots.rend() && shared_label.empty(); ++it)
    shared_label = it->x_label;
  g.x_labels_shown.resize(n);
  std::vector<std::string> x_label(n);
  std::vector<int> top(n), bottom(n);
  const int tick_text = line_height(tick_font);
  const int label_text = line_height(label_font);
  int chrome = 0;
  g.axes_title.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Axes& ax = fig.subplots[i];
    const bool last = i + 1 == n;
    g.x_labels_shown[i] = !fig.share_x || last;
    x_label[i] = fig.share_x ? (last ? shared_label : std::string()) : ax.x_label;
    // an axes title: one line over the plot area (at most the figure's width less its margins)
    g.axes_title[i] = detail::fit_text(text, ax.title, axes_title_font, fig.width_px - 2 * outer - 120, 1);
    top[i] = ax.title.empty() ? 12 : 12 + line_height(g.axes_title[i].font) + 10;
    bottom[i] = g.x_labels_shown[i] ? tick_len + tick_gap + tick_text + 10 : 10;
    if (!x_label[i].empty()) bottom[i] += label_gap + x_label_lines[i] * (label_text + line_gap) - line_gap - 4;
    chrome += top[i] + bottom[i];
  }
  const int plot_h = (static_cast<int>(n) * fig.subplot_height_px - chrome) / static_cast<int>(n);
  if (plot_h < 40)
    throw PlotError(fig.name, "subplot_height_px " + std::to_string(fig.subplot_height_px) +
                                  " leaves no room for the plot area; use at least 160");

  // y labels fit the side of their own plot area (so that none runs into the
  // next panel), then the y ticks (they only need the height), then the left
  // margin that fits both, the same for every subplot so the axes line up.
  g.yt.resize(n);
  g.y_label.resize(n);
  int widest = 0, label_lines = 0;
  for (std::size_t i = 0; i < n; ++i) {
    g.yt[i] = fitting_y_ticks(yr[i].first, yr[i].second, fig.subplots[i].log_y, plot_h);
    widest = std::max(widest, max_width(text, g.yt[i].labels, tick_font));
    g.y_label[i] = detail::fit_text(text, fig.subplots[i].y_label, label_font, plot_h, 2);
    if (!fig.subplots[i].y_label.empty())
      label_lines = std::max(label_lines, static_cast<int>(g.y_label[i].lines.size()));
  }
  const int label_band = label_lines > 0 ? label_lines * (label_text + line_gap) - line_gap + label_gap : 0;
  const int left = outer + label_band + widest + tick_gap + tick_len;
  g.y_label_x = outer;
  const int plot_w = fig.width_px - left - right_margin - legend_column;
  if (plot_w < 60) throw PlotError(fig.name, "width_px " + std::to_string(fig.width_px) + " leaves no room for the plot area");

  g.xt.resize(n);
  g.x_label.resize(n);
  int y = g.title_band;
  for (std::size_t i = 0; i < n; ++i) {
    const Axes& ax = fig.subplots[i];
    const int band_top = y;
    y += top[i];
    PlotArea a;
    a.rect = {left, y, plot_w, plot_h};
    a.x0 = xr[i].first;
    a.x1 = xr[i].second;
    a.y0 = yr[i].first;
    a.y1 = yr[i].second;
    a.log_x = ax.log_x;
    a.log_y = ax.log_y;
    g.areas.push_back(a);
    g.xt[i] = fitting_x_ticks(text, a.x0, a.x1, a.log_x, plot_w);
    g.x_label[i] = detail::fit_text(text, x_label[i], label_font, plot_w + right_margin / 2, 2);
    y += plot_h + bottom[i];
    g.panels.emplace_back(0, band_top, fig.width_px, y - band_top);
  }
  return g;
}

// ---- drawing one subplot ----------------------------------------------------


std::vector<cv::Point2d> pixel_path(const PlotArea& a, const std::vector<double>& x, const std::vector<double>& y,
                                    bool step) {
  const cv::Point2d gap(std::numeric_limits<double>::quiet_NaN(), 0.0);
  std::vector<cv::Point2d> pts;
  pts.reserve(step ? 2 * x.size() : x.size());
  for (std::size_t j = 0; j < x.size(); ++j) {
    if (!std::isfinite(x[j]) || !std::isfinite(y[j])) {
      pts.push_back(gap);
      continue;
    }
    pts.push_back(a.to_pixel(x[j], y[j]));
    if (step && j + 1 < x.size() && std::isfinite(x[j + 1])) pts.push_back(a.to_pixel(x[j + 1], y[j]));
  }
  return pts;
}

std::vector<std::vector<cv::Point2d>> band_polygons(const PlotArea& a, const Series& s) {
  std::vector<std::vector<cv::Point2d>> polys;
  std::vector<cv::Point2d> upper, lower;
  auto flush = [&] {
    if (upper.size() >= 2) {
      std::vector<cv::Point2d>& p = polys.emplace_back(upper);
      p.insert(p.end(), lower.rbegin(), lower.rend());
    }
    upper.clear();
    lower.clear();
  };
  const std::size_t n = s.x.size();
  for (std::size_t j = 0; j < n; ++j) {
    if (!std::isfinite(s.x[j]) || !std::isfinite(s.band_lo[j]) || !std::isfinite(s.band_hi[j])) {
      flush();
      continue;
    }
    upper.push_back(a.to_pixel(s.x[j], s.band_hi[j]));
    lower.push_back(a.to_pixel(s.x[j], s.band_lo[j]));
    if (s.step && j + 1 < n && std::isfinite(s.x[j + 1])) {
      upper.push_back(a.to_pixel(s.x[j + 1], s.band_hi[j]));
      lower.push_back(a.to_pixel(s.x[j + 1], s.band_lo[j]));
    }
  }
  flush();
  return polys;
}

void draw_grid(cv::Mat& img, const PlotArea& a, const AxisTicks& xt, const AxisTicks& yt) {
  const cv::Rect& r = a.rect;
  auto vline = [&](double v, const cv::Scalar& c) {
    const int px = static_cast<int>(std::lround(a.to_pixel(v, a.y0).x));
    if (px > r.x && px < r.x + r.width - 1) cv::line(img, {px, r.y}, {px, r.y + r.height - 1}, c, 1, cv::LINE_8);
  };
  auto hline = [&](double v, const cv::Scalar& c) {
    const int py = static_cast<int>(std::lround(a.to_pixel(a.x0, v).y));
    if (py > r.y && py < r.y + r.height - 1) cv::line(img, {r.x, py}, {r.x + r.width - 1, py}, c, 1, cv::LINE_8);
  };
  for (double v : xt.minor) vline(v, detail::minor_grid_color);
  for (double v : yt.minor) hline(v, detail::minor_grid_color);
  for (double v : xt.major) vline(v, detail::grid_color);
  for (double v : yt.major) hline(v, detail::grid_color);
}

void draw_frame_and_ticks(Canvas& canvas, const Text& text, const PlotArea& a, const AxisTicks& xt, const AxisTicks& yt,
                          bool x_labels, int panel) {
  cv::Mat& img = canvas.img;
  const cv::Rect& r = a.rect;
  const int bottom = r.y + r.height - 1, right = r.x + r.width - 1;
  cv::rectangle(img, {r.x - 1, r.y - 1}, {right + 1, bottom + 1}, detail::frame_color, 1, cv::LINE_8);
  auto x_tick = [&](double v, int len) {
    const int px = static_cast<int>(std::lround(a.to_pixel(v, a.y0).x));
    if (px >= r.x - 1 && px <= right + 1) cv::line(img, {px, bottom + 1}, {px, bottom + 1 + len}, detail::frame_color);
    return px;
  };
  auto y_tick = [&](double v, int len) {
    const int py = static_cast<int>(std::lround(a.to_pixel(a.x0, v).y));
    if (py >= r.y - 1 && py <= bottom + 1) cv::line(img, {r.x - 1 - len, py}, {r.x - 1, py}, detail::frame_color);
    return py;
  };
  for (double v : xt.minor) x_tick(v, tick_len - 2);
  for (double v : yt.minor) y_tick(v, tick_len - 2);
  for (std::size_t i = 0; i < xt.major.size(); ++i) {
    const int px = x_tick(xt.major[i], tick_len);
    if (x_labels)
      canvas.text(text, xt.labels[i], {px, bottom + 1 + tick_len + tick_gap}, tick_font, HAlign::center, VAlign::top,
               panel);
  }
  for (std::size_t i = 0; i < yt.major.size(); ++i) {
    const int py = y_tick(yt.major[i], tick_len);
    canvas.text(text, yt.labels[i], {r.x - 1 - tick_len - tick_gap, py}, tick_font, HAlign::right, VAlign::middle, panel);
  }
}

int outside_room(const Figure& fig) { return std::min(380, fig.width_px / 3); }

// Draws subplot i; false when its `best` legend has no free place inside
// the plot area and no column outside it to go to.
bool draw_subplot(Canvas& c, const Text& text, const Geometry& g, std::size_t i, const Axes& ax, int outside_w) {
  cv::Mat& img = c.img;
  const PlotArea& a = g.areas[i];
  const int panel = static_cast<int>(i);
  draw_grid(img, a, g.xt[i], g.yt[i]);
  // to tell the data's pixels from the grid's; kept from call to call (fresh megabytes are new pages to clear)
  thread_local cv::Mat before;
  img(a.rect).copyTo(before);

  for (std::size_t k = 0; k < ax.series.size(); ++k) {
    const Series& s = ax.series[k];
    if (!s.band_lo.empty()) detail::fill_polygons(img, a.rect, band_polygons(a, s), series_color(s, k), s.band_alpha);
  }
  for (std::size_t k = 0; k < ax.series.size(); ++k) {
    const Series& s = ax.series[k];
    const cv::Scalar color = series_color(s, k);
    detail::draw_path(img, a.rect, pixel_path(a, s.x, s.y, s.step), color, s.width, s.style);
    if (s.markers) {
      cv::Mat roi = img(a.rect);
      const int radius = std::max(2, static_cast<int>(std::lround(s.width * 1.3)));
      for (std::size_t j = 0; j < s.x.size(); ++j) {
        if (!std::isfinite(s.x[j]) || !std::isfinite(s.y[j])) continue;
        const cv::Point2d p = a.to_pixel(s.x[j], s.y[j]);
        if (p.x < a.rect.x - radius || p.x > a.rect.x + a.rect.width + radius || p.y < a.rect.y - radius ||
            p.y > a.rect.y + a.rect.height + radius)
          continue;
        const cv::Point cc(static_cast<int>(std::lround((p.x - a.rect.x) * 16)),
                           static_cast<int>(std::lround((p.y - a.rect.y) * 16)));
        cv::circle(roi, cc, radius * 16, color, cv::FILLED, cv::LINE_AA, 4);
      }
    }
    if (s.mark_missing) draw_missing_marks(img, a, s, color);
  }
  thread_local cv::Mat drawn, diff;  // as `before`
  {
    cv::absdiff(img(a.rect), before, diff);
    cv::cvtColor(diff, drawn, cv::COLOR_BGR2GRAY);
    cv::threshold(drawn, drawn, 0, 1, cv::THRESH_BINARY);
  }

  draw_frame_and_ticks(c, text, a, g.xt[i], g.yt[i], g.x_labels_shown[i], panel);

  const cv::Rect& r = a.rect;
  if (!ax.title.empty()) {
    const detail::FittedText& t = g.axes_title[i];
    c.text(text, t.lines.front(), {r.x + r.width / 2, r.y - 1 - 10}, t.font, HAlign::center, VAlign::bottom, panel);
  }
  if (!g.x_label[i].lines.empty() && !g.x_label[i].lines.front().empty()) {
    const int y = r.y + r.height + tick_len + tick_gap + line_height(tick_font) + label_gap;
    c.lines(text, g.x_label[i], r.x + r.width / 2, y, panel);
  }
  if (!ax.y_label.empty()) {
    const detail::FittedText& t = g.y_label[i];
    int x = g.y_label_x + line_height(t.font) / 2;
    for (const auto& l : t.lines) {
      c.vertical(text, l, {x, r.y + r.height / 2}, t.font, panel);
      x += line_height(t.font) + line_gap;
    }
  }

  if (ax.legend == LegendPos::none) return true;
  if (ax.legend != LegendPos::best) {
    const auto entries = legend_entries(text, ax, r.width - 2 * legend_inset);
    if (!entries.empty()) draw_legend(c, text, corner_box(r, ax.legend, legend_size(text, entries)), entries, panel, false);
    return true;
  }
  if (outside_w > 0) {  // a column beside the plot areas: every best legend goes there
    const auto entries = legend_entries(text, ax, outside_w);
    if (!entries.empty())
      draw_legend(c, text, {r.x + r.width + legend_gap, r.y, legend_size(text, entries).width, legend_size(text, entries).height},
                  entries, panel, true);
    return true;
  }
  const auto entries = legend_entries(text, ax, r.width - 2 * legend_inset);
  if (entries.empty()) return true;
  const cv::Size size = legend_size(text, entries);
  const auto place = free_place(drawn, r, size);
  if (!place) return false;
  draw_legend(c, text, *place, entries, panel, false);
  return true;
}

// The width a column of legends outside the plot areas needs.
int legend_column_width(const Figure& fig, const Text& text) {
  int w = 0;
  for (const Axes& ax : fig.subplots)
    if (ax.legend == LegendPos::best) {
      const auto entries = legend_entries(text, ax, outside_room(fig));
      if (!entries.empty()) w = std::max(w, legend_size(text, entries).width);
    }
  return w == 0 ? 0 : w + legend_gap;
}

// One pass of render() onto `image` (made the figure's size, cleared to the
// background): nullopt when a legend found no free place and there is no
// column outside the plot areas yet.
std::optional<RenderedFigure> render_pass(const Figure& fig, const Text& text, int legend_column, cv::Mat& image) {
  std::vector<int> x_lines(fig.subplots.size(), 1);
  Geometry g = compute(fig, text, legend_column, x_lines);
  for (std::size_t i = 0; i < g.x_label.size(); ++i) x_lines[i] = std::max<int>(1, static_cast<int>(g.x_label[i].lines.size()));
  if (std::any_of(x_lines.begin(), x_lines.end(), [](int n) { return n > 1; })) g = compute(fig, text, legend_column, x_lines);
  const Figure drawn = as_drawn(fig, g.areas);
  // the caption under the subplots
  std::vector<detail::FittedText> notes;
  int caption = 0;
  for (const auto& note : drawn.notes) {
    notes.push_back(detail::fit_text(text, note, note_font, fig.width_px - 2 * outer, 1000));
    caption += detail::fitted_height(notes.back(), line_gap) + 6;
  }
  const int subplots_bottom = g.height;
  if (caption > 0) g.height += caption + outer;
  image.create(g.height, g.width, CV_8UC3);
  image.setTo(detail::background);
  Canvas c{image, {}};
  c.layout.size = {g.width, g.height};
  c.layout.areas = g.areas;
  c.layout.panels = g.panels;
  c.layout.notes = drawn.notes;
  if (!fig.title.empty()) c.lines(text, g.title, g.width / 2, outer, -1);
  const int outside_w = legend_column > 0 ? legend_column - legend_gap : 0;
  for (std::size_t i = 0; i < drawn.subplots.size(); ++i)
    if (!draw_subplot(c, text, g, i, drawn.subplots[i], outside_w)) return std::nullopt;
  int y = subplots_bottom + 2;
  for (const auto& note : notes) {
    for (const auto& l : note.lines) {
      c.text(text, l, {outer, y}, note.font, HAlign::left, VAlign::top, -1);
      y += line_height(note.font) + line_gap;
    }
    y += 6 - line_gap;
  }
  return RenderedFigure{c.img, std::move(c.layout)};
}

// The figure drawn onto `image`, which it shares.
RenderedFigure render_onto(const Figure& fig, cv::Mat& image) {
  validate(fig);  // before the fonts, so data errors come first
  const Text& text = Text::get(fig.name);
  if (auto first = render_pass(fig, text, 0, image)) return std::move(*first);
  // a legend that covers data wherever it goes inside: every legend beside its plot area
  return std::move(*render_pass(fig, text, legend_column_width(fig, text), image));
}
}  // namespace

RenderedFigure render_with_layout(const Figure& fig) {
  cv::Mat image;  // the caller's to keep
  return render_onto(fig, image);
}

// The plot areas depend on where the legends go (a column beside them when
// none fits inside), so they are what a render finds.
std::vector<PlotArea> layout(const Figure& fig) { return render_with_layout(fig).layout.areas; }

cv::Mat render(const Figure& fig) { return render_with_layout(fig).image; }

void write_png(const Figure& fig, const std::filesystem::path& path) {
  // the canvas kept from figure to figure on this thread, as the scratch
  // images are: a fresh one is megabytes of new pages for the kernel to clear
  thread_local cv::Mat canvas;
  const RenderedFigure r = render_onto(fig, canvas);
  write_png(r.image, path, fig.name, layout_json(r.layout));
}

}  // namespace delaylab::reports
