#include "detail.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace delaylab::reports::detail {

namespace {

// Sub-pixel drawing: OpenCV takes fixed-point coordinates with `shift`
// fractional bits.
constexpr int shift = 4;
constexpr double scale = 1 << shift;

struct Box {
  double x0, y0, x1, y1;
};

Box grow(const cv::Rect& r, double m) {
  return {r.x - m, r.y - m, r.x + r.width - 1 + m, r.y + r.height - 1 + m};
}

bool finite(const cv::Point2d& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// Liang–Barsky: clips segment a→b to the box; false when nothing is left.
bool clip_segment(cv::Point2d& a, cv::Point2d& b, const Box& box) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  double t0 = 0.0, t1 = 1.0;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - box.x0, box.x1 - a.x, a.y - box.y0, box.y1 - a.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0.0) {
      if (t > t1) return false;
      t0 = std::max(t0, t);
    } else {
      if (t < t0) return false;
      t1 = std::min(t1, t);
    }
  }
  const cv::Point2d a0 = a;
  if (t1 < 1.0) b = {a0.x + t1 * dx, a0.y + t1 * dy};
  if (t0 > 0.0) a = {a0.x + t0 * dx, a0.y + t0 * dy};
  return true;
}

// Continuous pieces of the path inside the box.
std::vector<std::vector<cv::Point2d>> clip_path(const std::vector<cv::Point2d>& pts, const Box& box) {
  std::vector<std::vector<cv::Point2d>> runs;
  std::vector<cv::Point2d> run;
  auto flush = [&] {
    if (run.size() >= 2) runs.push_back(std::move(run));
    run.clear();
  };
  for (std::size_t i = 1; i < pts.size(); ++i) {
    if (!finite(pts[i - 1]) || !finite(pts[i])) {
      flush();
      continue;
    }
    cv::Point2d a = pts[i - 1], b = pts[i];
    if (!clip_segment(a, b, box)) {
      flush();
      continue;
    }
    if (run.empty() || run.back() != a) {
      flush();
      run.push_back(a);
    }
    run.push_back(b);
    if (b != pts[i]) flush();
  }
  flush();
  return runs;
}

cv::Point fixed(const cv::Point2d& p, const cv::Point& origin) {
  return {static_cast<int>(std::lround((p.x - origin.x) * scale)),
          static_cast<int>(std::lround((p.y - origin.y) * scale))};
}

// Splits a run into its "on" pieces for a dash pattern (on, off lengths in px).
void dash(const std::vector<cv::Point2d>& run, double on, double off, std::vector<std::vector<cv::Point2d>>& out) {
  bool drawing = true;
  double left = on;  // length left in the current phase
  std::vector<cv::Point2d> piece{run.front()};
  for (std::size_t i = 1; i < run.size(); ++i) {
    cv::Point2d a = run[i - 1];
    const cv::Point2d b = run[i];
    double len = std::hypot(b.x - a.x, b.y - a.y);
    while (len > 0.0) {
      const double step = std::min(len, left);
      const cv::Point2d c = a + (b - a) * (step / len);
      if (drawing) piece.push_back(c);
      len -= step;
      left -= step;
      a = c;
      if (left <= 1e-9) {
        if (drawing && piece.size() >= 2) out.push_back(piece);
        drawing = !drawing;
        left = drawing ? on : off;
        piece.assign(1, a);
      }
    }
  }
  if (drawing && piece.size() >= 2) out.push_back(std::move(piece));
}

void polylines(cv::Mat& roi, const std::vector<std::vector<cv::Point2d>>& runs, const cv::Point& origin,
               const cv::Scalar& color, int thickness) {
  std::vector<std::vector<cv::Point>> fx;
  fx.reserve(runs.size());
  for (const auto& run : runs) {
    auto& f = fx.emplace_back();
    f.reserve(run.size());
    for (const auto& p : run) {
      const cv::Point q = fixed(p, origin);
      if (f.empty() || f.back() != q) f.push_back(q);
    }
    if (f.size() == 1) f.push_back(f.front());  // a dot
  }
  cv::polylines(roi, fx, false, color, thickness, cv::LINE_AA, shift);
}

// Sutherland–Hodgman against one edge of the box: keep points with
// inside(p) true.
template <class Inside, class Cross>
std::vector<cv::Point2d> clip_edge(const std::vector<cv::Point2d>& poly, Inside inside, Cross cross) {
  std::vector<cv::Point2d> out;
  if (poly.empty()) return out;
  out.reserve(poly.size() + 4);
  cv::Point2d prev = poly.back();
  bool prev_in = inside(prev);
  for (const auto& p : poly) {
    const bool in = inside(p);
    if (in != prev_in) out.push_back(cross(prev, p));
    if (in) out.push_back(p);
    prev = p;
    prev_in = in;
  }
  return out;
}

std::vector<cv::Point2d> clip_polygon(std::vector<cv::Point2d> poly, const Box& b) {
  auto at_x = [](const cv::Point2d& p, const cv::Point2d& q, double x) {
    return cv::Point2d(x, p.y + (q.y - p.y) * (x - p.x) / (q.x - p.x));
  };
  auto at_y = [](const cv::Point2d& p, const cv::Point2d& q, double y) {
    return cv::Point2d(p.x + (q.x - p.x) * (y - p.y) / (q.y - p.y), y);
  };
  poly = clip_edge(poly, [&](const cv::Point2d& p) { return p.x >= b.x0; },
                   [&](const cv::Point2d& p, const cv::Point2d& q) { return at_x(p, q, b.x0); });
  poly = clip_edge(poly, [&](const cv::Point2d& p) { return p.x <= b.x1; },
                   [&](const cv::Point2d& p, const cv::Point2d& q) { return at_x(p, q, b.x1); });
  poly = clip_edge(poly, [&](const cv::Point2d& p) { return p.y >= b.y0; },
                   [&](const cv::Point2d& p, const cv::Point2d& q) { return at_y(p, q, b.y0); });
  poly = clip_edge(poly, [&](const cv::Point2d& p) { return p.y <= b.y1; },
                   [&](const cv::Point2d& p, const cv::Point2d& q) { return at_y(p, q, b.y1); });
  return poly;
}

}  // namespace

void draw_path(cv::Mat& img, const cv::Rect& clip, const std::vector<cv::Point2d>& pts, const cv::Scalar& color,
               double width, LineStyle style) {
  if (style == LineStyle::none || pts.size() < 2) return;
  const cv::Rect area = clip & cv::Rect(0, 0, img.cols, img.rows);
  if (area.empty()) return;
  const int thickness = std::max(1, static_cast<int>(std::lround(width)));
  auto runs = clip_path(pts, grow(area, thickness + 2.0));
  if (runs.empty()) return;
  if (style == LineStyle::dashed || style == LineStyle::dotted) {
    const double w = std::max(1.0, width);
    const double on = style == LineStyle::dashed ? 4.0 * w + 2.0 : 0.5;
    const double off = style == LineStyle::dashed ? 2.5 * w + 2.0 : 2.0 * w + 1.5;
    std::vector<std::vector<cv::Point2d>> pieces;
    for (const auto& run : runs) dash(run, on, off, pieces);
    runs = std::move(pieces);
  }
  cv::Mat roi = img(area);
  polylines(roi, runs, area.tl(), color, thickness);
}

void fill_polygons(cv::Mat& img, const cv::Rect& clip, const std::vector<std::vector<cv::Point2d>>& polys,
                   const cv::Scalar& color, double alpha) {
  const cv::Rect area = clip & cv::Rect(0, 0, img.cols, img.rows);
  if (area.empty() || polys.empty()) return;
  std::vector<std::vector<cv::Point>> fx;
  for (const auto& poly : polys) {
    const auto clipped = clip_polygon(poly, grow(area, 1.0));
    if (clipped.size() < 3) continue;
    auto& f = fx.emplace_back();
    f.reserve(clipped.size());
    for (const auto& p : clipped) f.push_back(fixed(p, area.tl()));
  }
  if (fx.empty()) return;
  cv::Mat roi = img(area);
  thread_local cv::Mat layer;  // kept from call to call: fresh megabytes are new pages to clear
  roi.copyTo(layer);
  cv::fillPoly(layer, fx, color, cv::LINE_AA, shift);
  cv::addWeighted(layer, alpha, roi, 1.0 - alpha, 0.0, roi);
}

void fill_rect(cv::Mat& img, const cv::Rect& r, const cv::Scalar& color, double alpha) {
  const cv::Rect area = r & cv::Rect(0, 0, img.cols, img.rows);
  if (area.empty()) return;
  cv::Mat roi = img(area);
  cv::Mat layer(roi.size(), roi.type(), color);
  cv::addWeighted(layer, alpha, roi, 1.0 - alpha, 0.0, roi);
}

}  // namespace delaylab::reports::detail
