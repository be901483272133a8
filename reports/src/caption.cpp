// The caption of a line figure: series that lie on each other (restyled so
// that both show) and points without a finite value (marked on the axis),
// each said in a note under the figure (figure_parts.hpp).
#include "figure_parts.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace delaylab::reports::detail {

// Series k and m (k < m) lie on each other: their points within half a pixel
// of each other wherever either is drawn (x too: in a trade-off figure x is a
// metric, and two schemes that are one law agree in it only to rounding).
namespace {

bool coincide(const PlotArea& a, const Series& p, const Series& q) {
  if (p.x.size() != q.x.size() || p.step != q.step) return false;
  std::size_t shared = 0;
  for (std::size_t j = 0; j < p.x.size(); ++j) {
    const bool pf = std::isfinite(p.x[j]) && std::isfinite(p.y[j]), qf = std::isfinite(q.x[j]) && std::isfinite(q.y[j]);
    if (pf != qf) return false;
    if (!pf) continue;
    const cv::Point2d u = a.to_pixel(p.x[j], p.y[j]), v = a.to_pixel(q.x[j], q.y[j]);
    if (!(std::abs(u.x - v.x) <= 0.5 && std::abs(u.y - v.y) <= 0.5)) return false;
    ++shared;
  }
  return shared >= 2;
}

std::string quoted(const Series& s, std::size_t k) {
  return s.label.empty() ? "series " + std::to_string(k + 1) : "'" + s.label + "'";
}

}  // namespace

Figure as_drawn(const Figure& fig, const std::vector<PlotArea>& areas) {
  Figure out = fig;
  // "'A' lies on 'B'" per restyling, gathered into one note each (a figure of
  // exact curves on their Monte Carlo lines would otherwise say it per line)
  std::vector<std::string> dashed, dotted;
  for (std::size_t i = 0; i < out.subplots.size(); ++i) {
    auto& series = out.subplots[i].series;
    for (std::size_t m = 1; m < series.size(); ++m)
      for (std::size_t k = 0; k < m; ++k) {
        if (!coincide(areas[i], fig.subplots[i].series[k], fig.subplots[i].series[m])) continue;
        Series& upper = series[m];
        const LineStyle under = series[k].style;
        if (upper.style == under || upper.style == LineStyle::solid)
          upper.style = under == LineStyle::dashed ? LineStyle::dotted : LineStyle::dashed;
        auto& pairs = upper.style == LineStyle::dotted ? dotted : dashed;
        const std::string pair = quoted(upper, m) + " lies on " + quoted(series[k], k);
        if (std::find(pairs.begin(), pairs.end(), pair) == pairs.end()) pairs.push_back(pair);
        break;
      }
    for (std::size_t k = 0; k < series.size(); ++k) {
      const Series& s = series[k];
      if (!s.mark_missing) continue;
      std::vector<std::string> at;
      bool top = false, bottom = false;
      for (std::size_t j = 0; j < s.x.size(); ++j)
        if (std::isfinite(s.x[j]) && !std::isfinite(s.y[j])) {
          at.push_back(format_value(s.x[j], 4));
          (s.y[j] > 0 ? top : bottom) = true;
        }
      if (at.empty()) continue;
      std::string where;
      for (std::size_t j = 0; j < at.size() && j < 6; ++j) where += (j ? ", " : "") + at[j];
      if (at.size() > 6) where += " and " + std::to_string(at.size() - 6) + " more";
      const std::string mark = top && bottom ? "× (bottom edge) or ▲ (top edge)" : top ? "▲ on the top edge" : "× on the bottom edge";
      out.notes.push_back(mark + ": " + quoted(s, k) + " has no finite value at x = " + where + " (" +
                          (s.missing_reason.empty() ? std::string("NaN or infinite") : s.missing_reason) + ").");
    }
  }
  for (const auto& [pairs, style] : {std::pair{&dashed, "dashed"}, std::pair{&dotted, "dotted"}}) {
    if (pairs->empty()) continue;
    std::string said;
    for (std::size_t j = 0; j < pairs->size(); ++j)
      said += (j == 0 ? "" : j + 1 == pairs->size() ? " and " : ", ") + (*pairs)[j];
    out.notes.insert(out.notes.begin() + static_cast<long>(fig.notes.size()),
                     said + " (within half a pixel at every point): " +
                         (pairs->size() == 1 ? "drawn " : "each drawn ") + style + " over it.");
  }
  // a note that holds for several panels is said once
  std::vector<std::string> once;
  for (auto& n : out.notes)
    if (std::find(once.begin(), once.end(), n) == once.end()) once.push_back(std::move(n));
  out.notes = std::move(once);
  return out;
}

void draw_missing_marks(cv::Mat& img, const PlotArea& a, const Series& s, const cv::Scalar& color) {
  const cv::Rect& r = a.rect;
  for (std::size_t j = 0; j < s.x.size(); ++j) {
    if (!std::isfinite(s.x[j]) || std::isfinite(s.y[j])) continue;
    const double px = a.to_pixel(s.x[j], a.y0).x;
    if (!(px >= r.x - 0.5 && px <= r.x + r.width - 0.5)) continue;
    const int x = static_cast<int>(std::lround(px));
    if (s.y[j] > 0) {  // +inf: a triangle pointing up, at the top edge
      const std::vector<cv::Point> tri{{x, r.y + 2}, {x - 6, r.y + 12}, {x + 6, r.y + 12}};
      cv::fillConvexPoly(img, tri, color, cv::LINE_AA);
    } else {  // NaN or −inf: a cross on the bottom edge
      const int y = r.y + r.height - 8;
      cv::line(img, {x - 6, y - 6}, {x + 6, y + 6}, color, 2, cv::LINE_AA);
      cv::line(img, {x - 6, y + 6}, {x + 6, y - 6}, color, 2, cv::LINE_AA);
    }
  }
}

}  // namespace delaylab::reports::detail
