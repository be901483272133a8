#include "font_face.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H
#include FT_OUTLINE_H
#include FT_BBOX_H
#include FT_SIZES_H
#include <hb.h>
#include <hb-ft.h>

#include <algorithm>
#include <climits>
#include <stdexcept>

namespace delaylab::reports::detail {

namespace {

// The module's offset that keeps outline coordinates positive, and its
// rounding of a 26.6 coordinate so offset to pixels (the same types, so the
// same wrap-around).
constexpr unsigned int outline_offset = 0x80000000u;
int to_pixels(unsigned int fixed) { return static_cast<int>((fixed + (1u << 5)) >> 6) - static_cast<int>(outline_offset >> 6); }

std::runtime_error freetype_error(const std::string& what, FT_Error e) {
  const char* reason = FT_Error_String(e);
  return std::runtime_error(what + ": FreeType error " + std::to_string(e) + (reason ? std::string(" (") + reason + ")" : ""));
}

}  // namespace

struct FontFace::Handles {
  FT_Library library = nullptr;
  FT_Face face = nullptr;
  hb_font_t* shaper = nullptr;
  std::unordered_map<int, FT_Size> sizes;  // by pixel height; the face owns them
  std::string file;
  ~Handles() {
    if (shaper) hb_font_destroy(shaper);
    if (face) FT_Done_Face(face);  // and its sizes
    if (library) FT_Done_FreeType(library);
  }
};

FontFace::FontFace(const std::filesystem::path& file) : ft_(std::make_unique<Handles>()) {
  ft_->file = file.string();
  if (const FT_Error e = FT_Init_FreeType(&ft_->library)) throw freetype_error("cannot start FreeType", e);
  if (const FT_Error e = FT_New_Face(ft_->library, ft_->file.c_str(), 0, &ft_->face))
    throw freetype_error("cannot open " + ft_->file, e);
  // made at once, as the module makes it: its glyph choice is what the module's is
  ft_->shaper = hb_ft_font_create(ft_->face, nullptr);
}

FontFace::~FontFace() = default;

const std::vector<unsigned>& FontFace::glyph_ids(const std::string& s) {
  if (const auto it = shaped_.find(s); it != shaped_.end()) return it->second;
  // The module's calls: the script guessed from the text, so that the
  // font's Latin ligatures apply ("fi" is one glyph)
  hb_buffer_t* buffer = hb_buffer_create();
  hb_buffer_add_utf8(buffer, s.c_str(), -1, 0, -1);
  hb_buffer_guess_segment_properties(buffer);
  hb_shape(ft_->shaper, buffer, nullptr, 0);
  unsigned int length = 0;
  const hb_glyph_info_t* info = hb_buffer_get_glyph_infos(buffer, &length);
  std::vector<unsigned> ids(length);
  for (unsigned int i = 0; i < length; ++i) ids[i] = info[i].codepoint;
  hb_buffer_destroy(buffer);
  if (shaped_.size() >= 100000) shaped_.clear();  // a long suite's texts: bounded memory
  return shaped_.emplace(s, std::move(ids)).first->second;
}

const FontFace::Glyph& FontFace::glyph(unsigned id, int px) {
  const std::uint64_t key = static_cast<std::uint64_t>(px) << 32 | id;
  if (const auto it = glyphs_.find(key); it != glyphs_.end()) return it->second;
  FT_Face face = ft_->face;
  auto size = ft_->sizes.find(px);
  if (size == ft_->sizes.end()) {
    FT_Size made = nullptr;
    if (const FT_Error e = FT_New_Size(face, &made)) throw freetype_error("cannot size " + ft_->file, e);
    size = ft_->sizes.emplace(px, made).first;
    FT_Activate_Size(made);
    if (const FT_Error e = FT_Set_Pixel_Sizes(face, static_cast<FT_UInt>(px), static_cast<FT_UInt>(px)))
      throw freetype_error("cannot set " + ft_->file + " to " + std::to_string(px) + " px", e);
  }
  FT_Activate_Size(size->second);
  const std::string at = ft_->file + ", glyph " + std::to_string(id) + " at " + std::to_string(px) + " px";
  if (const FT_Error e = FT_Load_Glyph(face, id, FT_LOAD_DEFAULT)) throw freetype_error("cannot load " + at, e);
  FT_GlyphSlot slot = face->glyph;
  Glyph g;
  g.bearing_x = slot->metrics.horiBearingX;
  g.bearing_y = slot->metrics.horiBearingY;
  g.advance_x = slot->advance.x;
  g.advance_y = slot->advance.y;
  // the box getTextSize takes, of the outline flipped upside down (exact: a
  // multiplication by ±1.0 in 16.16); translations by whole pixels move it
  // by as much, so it is kept untranslated
  g.empty = slot->outline.n_points == 0;
  if (!g.empty) {
    FT_Outline outline = slot->outline;
    const FT_Matrix flip = {1 << 16, 0, 0, -(1 << 16)};
    FT_Outline_Transform(&outline, &flip);
    FT_BBox box;
    if (const FT_Error e = FT_Outline_Get_BBox(&outline, &box)) throw freetype_error("cannot measure " + at, e);
    FT_Outline_Transform(&outline, &flip);  // back, for the rendering
    g.x_min = box.xMin, g.y_min = box.yMin, g.x_max = box.xMax, g.y_max = box.yMax;
  }
  if (const FT_Error e = FT_Render_Glyph(slot, FT_RENDER_MODE_NORMAL)) throw freetype_error("cannot render " + at, e);
  const FT_Bitmap& bitmap = slot->bitmap;
  g.rows = static_cast<int>(bitmap.rows);
  g.pitch = bitmap.pitch;
  if (g.rows > 0 && g.pitch > 0)
    g.coverage.assign(bitmap.buffer, bitmap.buffer + static_cast<std::size_t>(g.rows) * static_cast<std::size_t>(g.pitch));
  if (glyphs_.size() >= 100000) glyphs_.clear();
  return glyphs_.emplace(key, std::move(g)).first->second;
}

int FontFace::width(const std::string& s, int px) {
  if (s.empty() || px <= 0) return 0;
  // getTextSize: the union of the glyphs' boxes, each at the pen position
  // (y from −px, as the module starts it), in whole pixels
  int x0 = INT_MAX, x1 = INT_MIN, y0 = INT_MAX, y1 = INT_MIN;
  cv::Point pen(0, -px);
  const std::vector<unsigned>& ids = glyph_ids(s);
  if (ids.empty()) return 0;  // a text that starts with a NUL: the module's sum would overflow
  for (const unsigned id : ids) {
    const Glyph& g = glyph(id, px);
    FT_BBox box;
    if (!g.empty) {
      const FT_Pos dx = static_cast<FT_Pos>(outline_offset) + static_cast<FT_Pos>(pen.x << 6);
      const FT_Pos dy = static_cast<FT_Pos>(outline_offset) + static_cast<FT_Pos>((pen.y + px) << 6);
      box = {g.x_min + dx, g.y_min + dy, g.x_max + dx, g.y_max + dy};
    } else {
      // no outline (a space): the module's stand-in, the advance across and
      // the boxes so far up and down
      box.xMin = pen.x << 6;
      box.xMax = (pen.x << 6) + g.advance_x;
      box.yMin = y0;
      box.yMax = y1;
      box.xMin += outline_offset;
      box.xMax += outline_offset;
      box.yMin += outline_offset;
      box.yMax += outline_offset;
    }
    x0 = std::min(x0, to_pixels(static_cast<unsigned int>(box.xMin)));
    x1 = std::max(x1, to_pixels(static_cast<unsigned int>(box.xMax)));
    y0 = std::min(y0, to_pixels(static_cast<unsigned int>(box.yMin)));
    y1 = std::max(y1, to_pixels(static_cast<unsigned int>(box.yMax)));
    pen.x += static_cast<int>(g.advance_x >> 6);
    pen.y += static_cast<int>(g.advance_y >> 6);
  }
  return x1 - x0 + 1;
}

void FontFace::draw(cv::Mat& img, const std::string& s, cv::Point origin, int px, const cv::Scalar& color) {
  CV_Assert(img.type() == CV_8UC3);
  if (s.empty() || px <= 0) return;
  cv::Point pen = origin;
  for (const unsigned id : glyph_ids(s)) {
    const Glyph& g = glyph(id, px);
    const int top = pen.y - static_cast<int>(g.bearing_y >> 6);
    const int left = pen.x + static_cast<int>(g.bearing_x >> 6);
    for (int row = 0; row < g.rows; ++row) {
      if (top + row < 0) continue;
      if (top + row >= img.rows) break;
      const unsigned char* coverage = g.coverage.data() + static_cast<std::size_t>(row) * static_cast<std::size_t>(g.pitch);
      for (int col = 0; col < g.pitch; ++col) {
        const int cl = coverage[col];
        if (cl == 0) continue;
        if (left + col < 0) continue;
        if (left + col >= img.cols) break;
        // the module's blend, in double, truncated to 8 bits
        cv::Vec3b& p = img.at<cv::Vec3b>(top + row, left + col);
        const double alpha = static_cast<double>(cl) / 255.0;
        for (int c = 0; c < 3; ++c)
          p[c] = static_cast<unsigned char>(color[c] * alpha + static_cast<double>(p[c]) * (1.0 - alpha));
      }
    }
    pen.x += static_cast<int>(g.advance_x >> 6);
    pen.y += static_cast<int>(g.advance_y >> 6);
  }
}

}  // namespace delaylab::reports::detail
