#include "detail.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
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

}  // namespace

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

namespace {

std::unique_ptr<FontFace> load(const std::string& file, const std::string& plot_name) {
  const fs::path path = find_font(file, plot_name);
  try {
    return std::make_unique<FontFace>(path);
  } catch (const std::runtime_error& e) {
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
  std::string key = std::to_string(f.height_px) + (f.weight == Weight::bold ? 'b' : 'r') + s;
  if (const auto it = widths_.find(key); it != widths_.end()) return it->second;
  const int w = face(f.weight).width(s, f.height_px);
  if (widths_.size() >= 100000) widths_.clear();  // a long suite's texts: bounded memory
  widths_.emplace(std::move(key), w);
  return w;
}

cv::Rect Text::draw(cv::Mat& img, const std::string& s, cv::Point at, const Font& f, HAlign h, VAlign v) const {
  if (s.empty()) return {};
  int x = at.x;
  const int w = width(s, f);
  if (h != HAlign::left) x -= h == HAlign::center ? w / 2 : w;
  int baseline = at.y;
  switch (v) {
    case VAlign::top: baseline += cap_height(f); break;
    case VAlign::middle: baseline += (cap_height(f) + 1) / 2; break;
    case VAlign::baseline: break;
    case VAlign::bottom: baseline -= descent(f); break;
  }
  face(f.weight).draw(img, s, {x, baseline}, f.height_px, f.color);
  return {x, baseline - ascent(f), w, ascent(f) + descent(f)};
}

cv::Rect Text::draw_vertical(cv::Mat& img, const std::string& s, cv::Point at, const Font& f) const {
  if (s.empty()) return {};
  constexpr int pad = 3;
  const int w = width(s, f) + 2 * pad;
  const int h = cap_height(f) + descent(f) + 2 * pad;
  cv::Mat flat(h, w, CV_8UC3, background);
  draw(flat, s, {pad, pad}, f, HAlign::left, VAlign::top);
  cv::Mat up;
  cv::rotate(flat, up, cv::ROTATE_90_COUNTERCLOCKWISE);  // h wide, w tall
  const cv::Rect want(at.x - up.cols / 2, at.y - up.rows / 2, up.cols, up.rows);
  const cv::Rect fit = want & cv::Rect(0, 0, img.cols, img.rows);
  // the ink's box, rotated: the flat text's pad is not text
  const cv::Rect ink(want.x + pad + (cap_height(f) - ascent(f)) + 0, want.y + pad, ascent(f) + descent(f), w - 2 * pad);
  if (fit.empty()) return ink;
  cv::Mat dst = img(fit);
  cv::min(dst, up(fit - want.tl()), dst);
  return ink;
}

namespace {

// s without its last " (…)" group, when it ends with one; empty otherwise.
std::string without_last_group(const std::string& s) {
  if (s.empty() || s.back() != ')') return {};
  int depth = 0;
  for (std::size_t i = s.size(); i-- > 0;) {
    if (s[i] == ')') ++depth;
    if (s[i] == '(' && --depth == 0) {
      std::size_t end = i;
      while (end > 0 && s[end - 1] == ' ') --end;
      return end == i || end == 0 ? std::string() : s.substr(0, end);  // "var(y)" keeps its group
    }
  }
  return {};
}

// s wrapped at spaces into lines of at most max_width; empty when a word is
// wider or more than max_lines lines are needed.
std::vector<std::string> wrapped(const Text& text, const std::string& s, const Font& f, int max_width, int max_lines) {
  std::vector<std::string> lines;
  std::string line;
  std::size_t i = 0;
  while (i <= s.size()) {
    const std::size_t j = std::min(s.find(' ', i), s.size());
    const std::string word = s.substr(i, j - i);
    const std::string longer = line.empty() ? word : line + " " + word;
    if (text.width(longer, f) <= max_width) {
      line = longer;
    } else {
      if (line.empty() || text.width(word, f) > max_width) return {};
      lines.push_back(line);
      line = word;
    }
    i = j + 1;
  }
  if (!line.empty()) lines.push_back(line);
  if (static_cast<int>(lines.size()) > max_lines) return {};
  return lines;
}

// The longest start of s (whole UTF-8 characters) that fits with "…" after it.
std::string cut(const Text& text, const std::string& s, const Font& f, int max_width) {
  std::string t = s;
  while (!t.empty() && text.width(t + "…", f) > max_width) {
    t.pop_back();
    while (!t.empty() && (static_cast<unsigned char>(t.back()) & 0xC0) == 0x80) t.pop_back();  // a continuation byte
    if (!t.empty() && static_cast<unsigned char>(t.back()) >= 0xC0) t.pop_back();              // a lead byte left alone
  }
  while (!t.empty() && t.back() == ' ') t.pop_back();
  return t + "…";
}

}  // namespace

FittedText fit_text(const Text& text, const std::string& s, const Font& f, int max_width, int max_lines, int min_px) {
  std::vector<std::string> forms{s};  // s, then each shorter form
  for (std::string t = without_last_group(s); !t.empty(); t = without_last_group(t)) forms.push_back(t);
  Font font = f;
  for (;;) {
    for (const auto& form : forms)
      if (text.width(form, font) <= max_width) return {{form}, font};
    for (const auto& form : forms)
      if (auto lines = wrapped(text, form, font, max_width, max_lines); !lines.empty()) return {lines, font};
    if (font.height_px <= min_px) break;
    font.height_px -= 1;
  }
  return {{cut(text, forms.back(), font, max_width)}, font};
}

int fitted_height(const FittedText& t, int line_gap) {
  const int n = static_cast<int>(t.lines.size());
  return n * (Text::cap_height(t.font) + Text::descent(t.font)) + std::max(0, n - 1) * line_gap;
}

}  // namespace delaylab::reports::detail
