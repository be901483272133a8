#include "detail.hpp"

#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <filesystem>
#include <memory>

namespace delaylab::reports::detail {

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> font_dirs() {
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("DELAYLAB_FONT_DIR"); env != nullptr && *env != '\0') dirs.emplace_back(env);
  for (const char* d : {"/usr/share/fonts/truetype/dejavu", "/usr/share/fonts/dejavu", "/usr/share/fonts/TTF",
                        "/usr/share/fonts/truetype", "/usr/local/share/fonts", "/opt/homebrew/share/fonts"})
    dirs.emplace_back(d);
  return dirs;
}

fs::path find_font(const std::string& file, const std::string& plot_name) {
  std::string looked;
  for (const auto& dir : font_dirs()) {
    std::error_code ec;
    if (fs::is_regular_file(dir / file, ec)) return dir / file;
    looked += (looked.empty() ? "" : ", ") + dir.string();
  }
  throw PlotError(plot_name, "font file " + file + " not found (looked in " + looked +
                                 "); install the DejaVu fonts (Debian: fonts-dejavu-core) or set "
                                 "DELAYLAB_FONT_DIR to a folder that holds " + file);
}

cv::Ptr<cv::freetype::FreeType2> load(const std::string& file, const std::string& plot_name) {
  const fs::path path = find_font(file, plot_name);
  try {
    auto face = cv::freetype::createFreeType2();
    face->loadFontData(path.string(), 0);
    return face;
  } catch (const cv::Exception& e) {
    throw PlotError(plot_name, "cannot load font " + path.string() + ": " + e.what());
  }
}

}  // namespace

const Text& Text::get(const std::string& plot_name) {
  // FreeType faces are not safe to share between threads; one set per thread.
  thread_local std::unique_ptr<Text> fonts;
  if (!fonts) fonts = std::make_unique<Text>(load("DejaVuSans.ttf", plot_name), load("DejaVuSans-Bold.ttf", plot_name));
  return *fonts;
}

int Text::width(const std::string& s, const Font& f) const {
  if (s.empty()) return 0;
  int baseline = 0;
  return face(f.weight).getTextSize(s, f.height_px, -1, &baseline).width;
}

void Text::draw(cv::Mat& img, const std::string& s, cv::Point at, const Font& f, HAlign h, VAlign v) const {
  if (s.empty()) return;
  int x = at.x;
  if (h != HAlign::left) {
    const int w = width(s, f);
    x -= h == HAlign::center ? w / 2 : w;
  }
  int baseline = at.y;
  switch (v) {
    case VAlign::top: baseline += cap_height(f); break;
    case VAlign::middle: baseline += (cap_height(f) + 1) / 2; break;
    case VAlign::baseline: break;
    case VAlign::bottom: baseline -= descent(f); break;
  }
  face(f.weight).putText(img, s, {x, baseline}, f.height_px, f.color, -1, cv::LINE_AA, true);
}

void Text::draw_vertical(cv::Mat& img, const std::string& s, cv::Point at, const Font& f) const {
  if (s.empty()) return;
  constexpr int pad = 3;
  const int w = width(s, f) + 2 * pad;
  const int h = cap_height(f) + descent(f) + 2 * pad;
  cv::Mat flat(h, w, CV_8UC3, background);
  draw(flat, s, {pad, pad}, f, HAlign::left, VAlign::top);
  cv::Mat up;
  cv::rotate(flat, up, cv::ROTATE_90_COUNTERCLOCKWISE);  // h wide, w tall
  const cv::Rect want(at.x - up.cols / 2, at.y - up.rows / 2, up.cols, up.rows);
  const cv::Rect fit = want & cv::Rect(0, 0, img.cols, img.rows);
  if (fit.empty()) return;
  cv::Mat dst = img(fit);
  cv::min(dst, up(fit - want.tl()), dst);
}

}  // namespace delaylab::reports::detail
