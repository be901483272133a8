#include "delaylab/reports/heatmap.hpp"

#include "detail.hpp"
#include "figure_parts.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace delaylab::reports {

namespace {

using detail::Font;
using detail::HAlign;
using detail::Text;
using detail::VAlign;
using detail::Weight;

using detail::label_font;
using detail::tick_font;
using detail::title_font;
const Font cell_font{13};
const Font large_cell_font{15};

constexpr int outer = 14, tick_len = 5, tick_gap = 5, label_gap = 9;
constexpr int bar_gap = 26, bar_width = 22, nan_swatch = 16;

void check_axis(const std::string& name, const char* axis, const std::vector<double>& v, bool log) {
  if (v.empty()) throw PlotError(name, std::string("empty grid: no ") + axis + " values");
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]))
      throw PlotError(name, std::string(axis) + " values must be finite, got " + detail::num(v[i]) + " at index " +
                                std::to_string(i));
    if (log && !(v[i] > 0.0))
      throw PlotError(name, std::string("log ") + axis + " axis needs positive values, got " + detail::num(v[i]) +
                                " at index " + std::to_string(i));
    if (i > 0 && !(v[i] > v[i - 1]))
      throw PlotError(name, std::string(axis) + " values must be strictly increasing, got " + detail::num(v[i]) +
                                " after " + detail::num(v[i - 1]) + " at index " + std::to_string(i));
  }
}

bool any_nan(const Heatmap& m) {
  for (const auto& row : m.values)
    for (double v : row)
      if (!std::isfinite(v)) return true;
  return false;
}

void validate(const Heatmap& m) {
  const std::string& name = m.name;
  if (m.width_px < 300 || m.height_px < 250)
    throw PlotError(name, "heat map too small: " + std::to_string(m.width_px) + " × " + std::to_string(m.height_px) +
                              " px (at least 300 × 250)");
  check_axis(name, "x", m.x, m.log_x);
  check_axis(name, "y", m.y, m.log_y);
  if (m.values.size() != m.y.size())
    throw PlotError(name, "values has " + std::to_string(m.values.size()) + " rows but y has " +
                              std::to_string(m.y.size()) + " values");
  bool finite = false;
  for (std::size_t j = 0; j < m.values.size(); ++j) {
    if (m.values[j].size() != m.x.size())
      throw PlotError(name, "row " + std::to_string(j) + " of values has " + std::to_string(m.values[j].size()) +
                                " entries but x has " + std::to_string(m.x.size()) + " values");
    for (double v : m.values[j]) finite = finite || std::isfinite(v);
  }
  if (!finite)
    throw PlotError(name, "no finite values (all " + std::to_string(m.x.size() * m.y.size()) + " cells are NaN)");
  if (m.value_range) {
    const auto [lo, hi] = *m.value_range;
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
      throw PlotError(name, "value range [" + detail::num(lo) + ", " + detail::num(hi) +
                                "] must be finite with lower < upper");
  }
}

// Cell edges (n + 1) around centres c, half-way in T (log10 or identity).
std::vector<double> edges(const std::vector<double>& c, bool log) {
  auto t = [log](double v) { return log ? std::log10(v) : v; };
  auto inv = [log](double v) { return log ? std::pow(10.0, v) : v; };
  const std::size_t n = c.size();
  std::vector<double> e(n + 1);
  if (n == 1) {
    e[0] = inv(t(c[0]) - 0.5);
    e[1] = inv(t(c[0]) + 0.5);
    return e;
  }
  for (std::size_t i = 1; i < n; ++i) e[i] = inv(0.5 * (t(c[i - 1]) + t(c[i])));
  e[0] = inv(t(c[0]) - 0.5 * (t(c[1]) - t(c[0])));
  e[n] = inv(t(c[n - 1]) + 0.5 * (t(c[n - 1]) - t(c[n - 2])));
  return e;
}

Range value_limits(const Heatmap& m) {
  if (m.value_range) return *m.value_range;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& row : m.values)
    for (double v : row)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
    const double w = std::max(std::abs(lo) * 0.1, 0.5);
    return {lo - w, hi + w};
  }
  return {lo, hi};
}

std::vector<std::string> grid_labels(const std::vector<double>& v) {
  std::vector<std::string> labels;
  for (double x : v) labels.push_back(detail::format_value(x, 4));
  return labels;
}

int widest(const Text& text, const std::vector<std::string>& labels, const Font& f) {
  int w = 0;
  for (const auto& l : labels) w = std::max(w, text.width(l, f));
  return w;
}

struct Geometry {
  HeatmapLayout out;
  int title_band = 0;
  detail::FittedText title, x_label, y_label, value_label;  // fitted to their space (plot.hpp)
  std::vector<double> bar_ticks;
  std::vector<std::string> bar_labels;
  std::vector<std::string> x_labels, y_labels;
  int y_label_x = 0, value_label_x = 0;
  bool nan = false;
  cv::Rect nan_rect;
};

// m must have passed validate().
Geometry compute(const Heatmap& m, const Text& text) {
  Geometry g;
  const int label_text = Text::cap_height(label_font) + Text::descent(label_font);
  const int tick_text = Text::cap_height(tick_font) + Text::descent(tick_font);
  g.title = detail::fit_text(text, m.title, title_font, m.width_px - 2 * outer, 2);
  g.title_band = m.title.empty() ? 10 : outer + detail::fitted_height(g.title, 4) + 12;
  g.x_labels = grid_labels(m.x);
  g.y_labels = grid_labels(m.y);
  g.nan = any_nan(m);

  const auto [v0, v1] = value_limits(m);
  g.out.v0 = v0;
  g.out.v1 = v1;

  const int top = g.title_band + 8;
  int bottom = outer + tick_len + tick_gap + tick_text;
  if (!m.x_label.empty()) bottom += label_gap + label_text;
  const int plot_h = m.height_px - top - bottom;

  // The colour bar is as tall as the cells, less room for the NaN swatch.
  const int bar_h = plot_h - (g.nan ? nan_swatch + 16 : 0);
  if (plot_h < 60 || bar_h < 40)
    throw PlotError(m.name, "height_px " + std::to_string(m.height_px) + " leaves no room for the cells");
  g.bar_ticks = nice_ticks(v0, v1, std::clamp(bar_h / 60, 3, 8));
  g.bar_labels = detail::format_ticks(g.bar_ticks);
  int bar_label_w = widest(text, g.bar_labels, tick_font);
  if (g.nan) bar_label_w = std::max(bar_label_w, text.width("NaN", tick_font));

  const int left = outer + (m.y_label.empty() ? 0 : label_text + label_gap) + widest(text, g.y_labels, tick_font) +
                   tick_gap + tick_len;
  const int right = tick_len + tick_gap + bar_label_w + (m.value_label.empty() ? 0 : label_gap + label_text) + outer;
  const int plot_w = m.width_px - left - bar_gap - bar_width - right;
  if (plot_w < 60) throw PlotError(m.name, "width_px " + std::to_string(m.width_px) + " leaves no room for the cells");

  g.y_label_x = outer + label_text / 2;
  // the labels on one line each: shortened, else smaller, beside their own side
  g.x_label = detail::fit_text(text, m.x_label, label_font, plot_w, 1);
  g.y_label = detail::fit_text(text, m.y_label, label_font, plot_h, 1);
  g.value_label = detail::fit_text(text, m.value_label, label_font, bar_h, 1);
  g.value_label_x = m.width_px - outer - label_text / 2;

  const auto ex = edges(m.x, m.log_x), ey = edges(m.y, m.log_y);
  PlotArea& a = g.out.cells;
  a.rect = {left, top, plot_w, plot_h};
  a.x0 = ex.front();
  a.x1 = ex.back();
  a.y0 = ey.front();
  a.y1 = ey.back();
  a.log_x = m.log_x;
  a.log_y = m.log_y;
  g.out.colorbar = {left + plot_w + bar_gap, top, bar_width, bar_h};
  if (g.nan) g.nan_rect = {g.out.colorbar.x, top + plot_h - nan_swatch, bar_width, nan_swatch};
  return g;
}

// Pixel boundaries of the cells along one axis: n + 1 increasing values.
std::vector<int> pixel_edges(const PlotArea& a, const std::vector<double>& e, bool horizontal) {
  std::vector<int> px(e.size());
  for (std::size_t i = 0; i < e.size(); ++i) {
    const cv::Point2d p = horizontal ? a.to_pixel(e[i], a.y0) : a.to_pixel(a.x0, e[i]);
    px[i] = static_cast<int>(std::lround(horizontal ? p.x : p.y));
  }
  if (horizontal) {
    px.back() = a.rect.x + a.rect.width;  // exclusive end
  } else {
    px.front() = a.rect.y + a.rect.height;  // the bottom edge, exclusive
    std::reverse(px.begin(), px.end());
  }
  return px;
}

// Every stride-th label so that neighbours do not overlap.
std::size_t label_stride(double spacing_px, double need_px) {
  if (spacing_px <= 0.0) return 1;
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(need_px / spacing_px)));
}

// The caption: the notes, wrapped to the image's width, in a band added
// below the map (as a line figure's, figure.cpp).
void add_caption(RenderedFigure& out, const Heatmap& m, const Text& text) {
  std::vector<detail::FittedText> notes;
  int caption = 0;
  for (const auto& note : m.notes) {
    notes.push_back(detail::fit_text(text, note, detail::note_font, m.width_px - 2 * outer, 1000));
    caption += detail::fitted_height(notes.back(), detail::line_gap) + 6;
  }
  cv::Mat img(m.height_px + caption + outer, m.width_px, CV_8UC3, detail::background);
  out.image.copyTo(img(cv::Rect(0, 0, m.width_px, m.height_px)));
  int y = m.height_px + 2;
  for (const auto& note : notes) {
    for (const auto& line : note.lines) {
      const cv::Rect box = text.draw(img, line, {outer, y}, note.font, HAlign::left, VAlign::top);
      out.layout.texts.push_back({line, box, -1});
      y += detail::line_height(note.font) + detail::line_gap;
    }
    y += 6 - detail::line_gap;
  }
  out.image = img;
  out.layout.size = {img.cols, img.rows};
  out.layout.notes = m.notes;
}

}  // namespace

HeatmapLayout layout(const Heatmap& m) {
  validate(m);
  return compute(m, Text::get(m.name)).out;
}

RenderedFigure render_with_layout(const Heatmap& m) {
  validate(m);
  const Text& text = Text::get(m.name);
  const Geometry g = compute(m, text);
  const PlotArea& a = g.out.cells;
  const cv::Rect& r = a.rect;
  RenderedFigure out{cv::Mat(m.height_px, m.width_px, CV_8UC3, detail::background), {}};
  cv::Mat& img = out.image;
  FigureLayout& l = out.layout;
  l.size = {m.width_px, m.height_px};
  l.areas = {a};
  l.panels = {{0, 0, m.width_px, m.height_px}};  // one panel: the whole image
  auto record = [&](const std::string& s, const cv::Rect& box, int panel) {
    if (!s.empty()) l.texts.push_back({s, box, panel});
  };
  int title_y = outer;
  for (const auto& line : g.title.lines) {
    record(line, text.draw(img, line, {m.width_px / 2, title_y}, g.title.font, HAlign::center, VAlign::top), -1);
    title_y += Text::cap_height(g.title.font) + Text::descent(g.title.font) + 4;
  }

  // Cells.
  const std::vector<int> px = pixel_edges(a, edges(m.x, m.log_x), true);
  const std::vector<int> py_top_down = pixel_edges(a, edges(m.y, m.log_y), false);  // row edges, top first
  const std::size_t nx = m.x.size(), ny = m.y.size();
  const double span = g.out.v1 - g.out.v0;
  int min_w = std::numeric_limits<int>::max(), min_h = std::numeric_limits<int>::max();
  for (std::size_t i = 0; i < nx; ++i) min_w = std::min(min_w, px[i + 1] - px[i]);
  for (std::size_t j = 0; j < ny; ++j) min_h = std::min(min_h, py_top_down[j + 1] - py_top_down[j]);
  const bool separators = min_w >= 12 && min_h >= 12;
  for (std::size_t j = 0; j < ny; ++j) {
    // values row j is y[j]; rows are drawn bottom-up.
    const int y_top = py_top_down[ny - 1 - j], y_bottom = py_top_down[ny - j];
    for (std::size_t i = 0; i < nx; ++i) {
      const double v = m.values[j][i];
      const Color c = std::isfinite(v) ? viridis((v - g.out.v0) / span) : heatmap_nan_color;
      const cv::Rect cell(px[i], y_top, px[i + 1] - px[i], y_bottom - y_top);
      cv::rectangle(img, cell, detail::bgr(c), cv::FILLED, cv::LINE_8);
      if (separators) cv::rectangle(img, cell, detail::background, 1, cv::LINE_8);
      if (!m.annotate) continue;
      const std::string s = detail::format_value(v, 3);
      Font f = min_w >= 60 && min_h >= 40 ? large_cell_font : cell_font;  // one size for all cells
      const int tw = text.width(s, f);
      if (tw + 6 > cell.width || Text::cap_height(f) + Text::descent(f) + 4 > cell.height) continue;
      const double luma = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
      f.color = luma > 130.0 ? detail::text_color : cv::Scalar(255, 255, 255);
      record(s, text.draw(img, s, {cell.x + cell.width / 2, cell.y + cell.height / 2}, f, HAlign::center, VAlign::middle), 0);
    }
  }
  cv::rectangle(img, {r.x - 1, r.y - 1}, {r.x + r.width, r.y + r.height}, detail::frame_color, 1, cv::LINE_8);

  // Ticks at the grid values.
  const int bottom = r.y + r.height;  // first row below the cells
  {
    double spacing = std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < nx; ++i) spacing = std::min(spacing, a.to_pixel(m.x[i], a.y0).x - a.to_pixel(m.x[i - 1], a.y0).x);
    const std::size_t stride = nx > 1 ? label_stride(spacing, widest(text, g.x_labels, tick_font) + 12) : 1;
    for (std::size_t i = 0; i < nx; i += stride) {
      const int x = static_cast<int>(std::lround(a.to_pixel(m.x[i], a.y0).x));
      cv::line(img, {x, bottom}, {x, bottom + tick_len}, detail::frame_color);
      record(g.x_labels[i], text.draw(img, g.x_labels[i], {x, bottom + tick_len + tick_gap}, tick_font, HAlign::center, VAlign::top), 0);
    }
  }
  {
    double spacing = std::numeric_limits<double>::infinity();
    for (std::size_t j = 1; j < ny; ++j) spacing = std::min(spacing, a.to_pixel(a.x0, m.y[j - 1]).y - a.to_pixel(a.x0, m.y[j]).y);
    const std::size_t stride = ny > 1 ? label_stride(spacing, 2.0 * Text::cap_height(tick_font)) : 1;
    for (std::size_t j = 0; j < ny; j += stride) {
      const int y = static_cast<int>(std::lround(a.to_pixel(a.x0, m.y[j]).y));
      cv::line(img, {r.x - 1 - tick_len, y}, {r.x - 1, y}, detail::frame_color);
      record(g.y_labels[j],
             text.draw(img, g.y_labels[j], {r.x - 1 - tick_len - tick_gap, y}, tick_font, HAlign::right, VAlign::middle), 0);
    }
  }
  if (!m.x_label.empty()) {
    const int y = bottom + tick_len + tick_gap + Text::cap_height(tick_font) + Text::descent(tick_font) + label_gap;
    const std::string& s = g.x_label.lines.front();
    record(s, text.draw(img, s, {r.x + r.width / 2, y}, g.x_label.font, HAlign::center, VAlign::top), 0);
  }
  if (!m.y_label.empty()) {
    const std::string& s = g.y_label.lines.front();
    record(s, text.draw_vertical(img, s, {g.y_label_x, r.y + r.height / 2}, g.y_label.font), 0);
  }

  // Colour bar: v1 at the top row, v0 at the bottom row.
  const cv::Rect& bar = g.out.colorbar;
  for (int row = 0; row < bar.height; ++row) {
    const double t = bar.height > 1 ? 1.0 - static_cast<double>(row) / (bar.height - 1) : 0.5;
    cv::line(img, {bar.x, bar.y + row}, {bar.x + bar.width - 1, bar.y + row}, detail::bgr(viridis(t)), 1, cv::LINE_8);
  }
  cv::rectangle(img, {bar.x - 1, bar.y - 1}, {bar.x + bar.width, bar.y + bar.height}, detail::frame_color, 1, cv::LINE_8);
  const int bar_right = bar.x + bar.width;
  for (std::size_t k = 0; k < g.bar_ticks.size(); ++k) {
    const double f = (g.bar_ticks[k] - g.out.v0) / span;
    const int y = bar.y + static_cast<int>(std::lround((1.0 - f) * (bar.height - 1)));
    cv::line(img, {bar_right, y}, {bar_right + tick_len, y}, detail::frame_color);
    record(g.bar_labels[k],
           text.draw(img, g.bar_labels[k], {bar_right + tick_len + tick_gap, y}, tick_font, HAlign::left, VAlign::middle), 0);
  }
  if (g.nan) {
    const cv::Rect& s = g.nan_rect;
    cv::rectangle(img, s, detail::bgr(heatmap_nan_color), cv::FILLED, cv::LINE_8);
    cv::rectangle(img, {s.x - 1, s.y - 1}, {s.x + s.width, s.y + s.height}, detail::frame_color, 1, cv::LINE_8);
    record("NaN", text.draw(img, "NaN", {bar_right + tick_len + tick_gap, s.y + s.height / 2}, tick_font, HAlign::left,
                            VAlign::middle), 0);
  }
  if (!m.value_label.empty()) {
    const std::string& s = g.value_label.lines.front();
    record(s, text.draw_vertical(img, s, {g.value_label_x, bar.y + bar.height / 2}, g.value_label.font), 0);
  }
  if (!m.notes.empty()) add_caption(out, m, text);
  return out;
}

cv::Mat render(const Heatmap& m) { return render_with_layout(m).image; }

void write_png(const Heatmap& m, const std::filesystem::path& path) {
  const RenderedFigure r = render_with_layout(m);
  write_png(r.image, path, m.name, layout_json(r.layout));
}

}  // namespace delaylab::reports
