#include "output_name.hpp"
#include "utf8.hpp"

namespace delaylab {

std::string output_name_problem(std::string_view name) {
  if (name.empty()) return "it is empty";
  if (name.find_first_of("/\\") != std::string_view::npos) return "it contains a path separator (/ or \\)";
  for (const char c : name)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "it contains a control character";
  if (name == "." || name == "..") return "it is '" + std::string(name) + "'";
  if (name.front() == '.') return "it starts with a dot";
  if (name.size() > 100) return "it is longer than 100 bytes";
  if (!is_utf8(name)) return "it is not UTF-8 text (summary.json records it as text)";
  return "";
}

}  // namespace delaylab
