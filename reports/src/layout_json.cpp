// A figure's layout as JSON (plot.hpp: layout_json), the text that
// write_png stores in the PNG.
#include <delaylab/reports/plot.hpp>

#include <cstdio>
#include <string>

namespace delaylab::reports {

namespace {

void add_box(std::string& s, const cv::Rect& r) {
  s += "[" + std::to_string(r.x) + "," + std::to_string(r.y) + "," + std::to_string(r.width) + "," +
       std::to_string(r.height) + "]";
}
void add_string(std::string& s, const std::string& t) {
  s += '"';
  for (char ch : t) {
    if (ch == '"' || ch == '\\') s += '\\';
    if (static_cast<unsigned char>(ch) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned char>(ch));
      s += b;
      continue;
    }
    s += ch;
  }
  s += '"';
}

}  // namespace

std::string layout_json(const FigureLayout& l) {
  std::string s = "{\"size\":[" + std::to_string(l.size.width) + "," + std::to_string(l.size.height) + "],\"panels\":[";
  for (std::size_t i = 0; i < l.panels.size(); ++i) {
    if (i) s += ",";
    add_box(s, l.panels[i]);
  }
  s += "],\"areas\":[";
  for (std::size_t i = 0; i < l.areas.size(); ++i) {
    if (i) s += ",";
    add_box(s, l.areas[i].rect);
  }
  s += "],\"texts\":[";
  for (std::size_t i = 0; i < l.texts.size(); ++i) {
    s += i ? ",{\"text\":" : "{\"text\":";
    add_string(s, l.texts[i].text);
    s += ",\"box\":";
    add_box(s, l.texts[i].box);
    s += ",\"panel\":" + std::to_string(l.texts[i].panel) + "}";
  }
  s += "],\"legends\":[";
  for (std::size_t i = 0; i < l.legends.size(); ++i) {
    s += i ? ",{\"box\":" : "{\"box\":";
    add_box(s, l.legends[i].box);
    s += ",\"entries\":[";
    for (std::size_t k = 0; k < l.legends[i].entries.size(); ++k) {
      if (k) s += ",";
      add_box(s, l.legends[i].entries[k]);
    }
    s += "],\"panel\":" + std::to_string(l.legends[i].panel) + ",\"outside\":" + (l.legends[i].outside ? "true" : "false") + "}";
  }
  s += "],\"notes\":[";
  for (std::size_t i = 0; i < l.notes.size(); ++i) {
    if (i) s += ",";
    add_string(s, l.notes[i]);
  }
  return s + "]}";
}

}  // namespace delaylab::reports
