// Internal to delaylab_reports: text, drawing primitives, number formatting.
#pragma once

#include "delaylab/reports/palette.hpp"
#include "delaylab/reports/plot.hpp"

#include "font_face.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <unordered_map>
#include <vector>

namespace delaylab::reports::detail {

// ---- colours -------------------------------------------------------------

inline cv::Scalar bgr(Color c) { return {double(c.b), double(c.g), double(c.r)}; }

inline const cv::Scalar background{255, 255, 255};
inline const cv::Scalar text_color{34, 34, 34};
inline const cv::Scalar frame_color{80, 80, 80};
inline const cv::Scalar grid_color{226, 226, 226};
inline const cv::Scalar minor_grid_color{242, 242, 242};

// ---- text (FreeType, DejaVu Sans) ---------------------------------------

enum class Weight { regular, bold };
enum class HAlign { left, center, right };
/// top: the cap height's top; middle: half the cap height; baseline; bottom:
/// the descender line.
enum class VAlign { top, middle, baseline, bottom };

struct Font {
  int height_px = 14;
  Weight weight = Weight::regular;
  cv::Scalar color = text_color;
};

/// The type sizes every figure shares, in pixels.
inline const Font title_font{22, Weight::bold};
inline const Font label_font{16};
inline const Font tick_font{14};

/// The font file's path: DELAYLAB_FONT_DIR first, then the usual folders;
/// throws PlotError naming plot_name, and what to install, when none has it.
std::filesystem::path find_font(const std::string& file, const std::string& plot_name);

/// DejaVu Sans regular and bold, loaded once per thread.
class Text {
 public:
  /// The calling thread's fonts; throws PlotError naming plot_name when the
  /// font files cannot be found or loaded.
  static const Text& get(const std::string& plot_name);

  [[nodiscard]] int width(const std::string& s, const Font& f) const;
  [[nodiscard]] static int cap_height(const Font& f) { return (f.height_px * 73 + 50) / 100; }
  [[nodiscard]] static int descent(const Font& f) { return (f.height_px * 24 + 50) / 100; }
  /// DejaVu Sans's ascender (0.93 em): the top of "(", "Å" and "ŷ".
  [[nodiscard]] static int ascent(const Font& f) { return (f.height_px * 93 + 50) / 100; }

  /// Draws s with its alignment point at `at`; returns its box (ascender to
  /// descender, first to last advance) in img's pixels.
  cv::Rect draw(cv::Mat& img, const std::string& s, cv::Point at, const Font& f, HAlign h, VAlign v) const;
  /// Draws s rotated 90° counter-clockwise (reading upwards), centred on `at`;
  /// returns its box. Dark text on a light background only (it is merged by
  /// per-channel minimum).
  cv::Rect draw_vertical(cv::Mat& img, const std::string& s, cv::Point at, const Font& f) const;

  Text(std::unique_ptr<FontFace> regular, std::unique_ptr<FontFace> bold)
      : regular_(std::move(regular)), bold_(std::move(bold)) {}

 private:
  [[nodiscard]] FontFace& face(Weight w) const { return w == Weight::bold ? *bold_ : *regular_; }
  std::unique_ptr<FontFace> regular_, bold_;  // their caches change as they draw: the thread's own
  // Widths measured so far, by weight, size and text: fitting a figure's
  // texts measures the same strings again and again (each candidate size
  // and wrapping, each layout pass), and each measurement walks the text's
  // glyphs (their shapes and boxes are FontFace's caches). The Text is the
  // thread's own (get()).
  mutable std::unordered_map<std::string, int> widths_;
};

/// A text fitted into a width (plot.hpp: shortened, else wrapped onto at
/// most max_lines lines, else smaller down to min_px, else cut with "…").
struct FittedText {
  std::vector<std::string> lines;
  Font font;
};
FittedText fit_text(const Text& text, const std::string& s, const Font& f, int max_width, int max_lines,
                    int min_px = 11);
/// The height a fitted text's lines take, line_gap pixels apart.
int fitted_height(const FittedText& t, int line_gap);

// ---- drawing ----------------------------------------------------------------

/// Draws a polyline given in image pixel coordinates, clipped to `clip`; a
/// point with a NaN coordinate breaks the line.
void draw_path(cv::Mat& img, const cv::Rect& clip, const std::vector<cv::Point2d>& pts, const cv::Scalar& color,
               double width, LineStyle style);

/// Fills polygons (image pixel coordinates) clipped to `clip`, blended with
/// opacity alpha.
void fill_polygons(cv::Mat& img, const cv::Rect& clip, const std::vector<std::vector<cv::Point2d>>& polys,
                   const cv::Scalar& color, double alpha);

/// Blends a filled rectangle with opacity alpha.
void fill_rect(cv::Mat& img, const cv::Rect& r, const cv::Scalar& color, double alpha);

// ---- numbers ------------------------------------------------------------

/// Labels for ticks: a common number of decimals from the tick spacing, a
/// real minus sign, "%g" style for very large or small magnitudes.
std::vector<std::string> format_ticks(const std::vector<double>& ticks);
/// Labels for decades 10^k: plain decimals when all are in 10^-3..10^4,
/// else "10" with a superscript exponent.
std::vector<std::string> format_decades(const std::vector<double>& decades);
/// A value with `significant` significant digits and a real minus sign.
std::string format_value(double v, int significant);
/// "%g" (for error messages).
std::string num(double v);

/// Major ticks and their labels plus minor ticks for one axis over [lo, hi].
struct AxisTicks {
  std::vector<double> major;
  std::vector<std::string> labels;
  std::vector<double> minor;
};
AxisTicks axis_ticks(double lo, double hi, bool log, int target_count);

}  // namespace delaylab::reports::detail
