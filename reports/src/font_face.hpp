// One TrueType face, measured and drawn as OpenCV's FreeType module does it
// (cv::freetype::FreeType2: getTextSize, and putText filled and
// anti-aliased), pixel for pixel, but from caches. The module sets the pixel
// size again on every call, which makes FreeType run the font's size program
// again, and then shapes the text and loads, hints and renders every glyph
// anew: that was most of the time a figure's text took. Here each pixel
// height has a size object of its own (its program runs once), each glyph is
// hinted and rendered once per height, and each text shaped once. The same
// FreeType and HarfBuzz calls, in the same order, give the same glyphs; the
// positions and the blend are the module's arithmetic (tests/unit/
// font_face_test.cpp compares the two).
//
// Not safe to share between threads: each thread has its own (Text::get).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace delaylab::reports::detail {

class FontFace {
 public:
  /// Opens the font file; throws std::runtime_error with FreeType's reason.
  explicit FontFace(const std::filesystem::path& file);
  ~FontFace();
  FontFace(const FontFace&) = delete;
  FontFace& operator=(const FontFace&) = delete;

  /// The width getTextSize(s, px, -1, …) gives.
  [[nodiscard]] int width(const std::string& s, int px);
  /// putText(img, s, origin, px, color, -1, LINE_AA, true): s on the
  /// baseline through origin, on an 8-bit, 3-channel image.
  void draw(cv::Mat& img, const std::string& s, cv::Point origin, int px, const cv::Scalar& color);

 private:
  // A glyph at one pixel height, as the module reads it from FreeType's
  // glyph slot: the outline's box flipped (y down, 26.6 fixed point), empty
  // for an outline without points; the metrics and advance (26.6); the
  // rendered 8-bit coverage, rows × pitch.
  struct Glyph {
    bool empty = true;
    long x_min = 0, y_min = 0, x_max = 0, y_max = 0;
    long bearing_x = 0, bearing_y = 0, advance_x = 0, advance_y = 0;
    int rows = 0, pitch = 0;
    std::vector<unsigned char> coverage;
  };
  struct Handles;
  const std::vector<unsigned>& glyph_ids(const std::string& s);
  const Glyph& glyph(unsigned id, int px);

  std::unique_ptr<Handles> ft_;  // FreeType's and HarfBuzz's objects (font_face.cpp)
  std::unordered_map<std::uint64_t, Glyph> glyphs_;  // by px << 32 | glyph id
  std::unordered_map<std::string, std::vector<unsigned>> shaped_;
};

}  // namespace delaylab::reports::detail
