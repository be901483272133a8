// The plots' text (reports/src/font_face.hpp) measures and draws every
// pixel as OpenCV's FreeType module does, from its caches: the same widths
// and the same image, for the texts the figures write (Greek, sub- and
// superscripts, the minus sign, "…", spaces at either end), in both weights,
// at every size the figures use, clipped at every edge, on a background of
// many colours (the blend reads it), sizes taken in turn so that a cached
// glyph of one size is drawn between glyphs of others.
#include "detail.hpp"  // reports/src

#include <catch2/catch.hpp>

#include <opencv2/freetype.hpp>
#include <opencv2/imgproc.hpp>

#include <string>
#include <vector>

using namespace delaylab::reports::detail;

namespace {

const std::vector<std::string> texts = {
    "var(e)",
    "Rw/Rv = 0.01",
    "−0.25",
    "1e-05",
    "σ²(y − ŷ)",
    "ŷ(t+d|t), α = 0.9, λ",
    "u(t) − u(t−1) … Δu",
    "Fig. 4: KFP (steady state) + PI",
    " leading",
    "trailing ",
    "two  spaces",
    " ",
    "x₁ x² ×10³ ≤ ≥ ± ∞ °",
    "fi fl ffi AVAWAT To",
    "Ωμ∑√∫",
};

cv::Mat many_colours(int rows, int cols) {
  cv::Mat img(rows, cols, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
  return img;
}

cv::Ptr<cv::freetype::FreeType2> module_face(const std::string& file) {
  auto face = cv::freetype::createFreeType2();
  face->loadFontData(find_font(file, "test").string(), 0);
  return face;
}

}  // namespace

TEST_CASE("the plots' text is measured and drawn as OpenCV's FreeType module does, pixel for pixel", "[text]") {
  cv::theRNG().state = 29;
  for (const std::string file : {"DejaVuSans.ttf", "DejaVuSans-Bold.ttf"}) {
    FontFace ours(find_font(file, "test"));
    const auto module = module_face(file);
    for (const int px : {11, 14, 16, 22, 13, 40, 14, 9}) {
      for (const std::string& s : texts) {
        INFO(file << " at " << px << " px: '" << s << "'");
        int baseline = 0;
        CHECK(ours.width(s, px) == module->getTextSize(s, px, -1, &baseline).width);
        // inside, and across each edge of the image
        for (const cv::Point at : {cv::Point(20, 2 * px), cv::Point(-7, px / 2), cv::Point(150, 61), cv::Point(3, 30)}) {
          const cv::Mat bg = many_colours(64, 160);
          cv::Mat a = bg.clone(), b = bg.clone();
          const cv::Scalar color(23 + px, 140, 201 - px);
          ours.draw(a, s, at, px, color);
          module->putText(b, s, at, px, color, -1, cv::LINE_AA, true);
          INFO("at (" << at.x << ", " << at.y << ")");
          CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
          if (s.find_first_not_of(' ') != std::string::npos && at.x == 20) CHECK(cv::norm(a, bg, cv::NORM_INF) > 0);
        }
      }
    }
  }
}

TEST_CASE("a text that starts with NUL is empty, and a missing font file is named", "[text]") {
  FontFace ours(find_font("DejaVuSans.ttf", "test"));
  CHECK(ours.width(std::string("\0abc", 4), 14) == 0);
  cv::Mat img(20, 20, CV_8UC3, cv::Scalar::all(255));
  ours.draw(img, std::string("\0abc", 4), {2, 15}, 14, cv::Scalar::all(0));
  CHECK(cv::countNonZero(img.reshape(1) != 255) == 0);
  CHECK_THROWS_WITH(FontFace("/nonexistent/DejaVuSans.ttf"), Catch::Contains("/nonexistent/DejaVuSans.ttf"));
}
