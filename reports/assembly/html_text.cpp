// Text for the HTML page: escaping, and numbers kept on one line (report.hpp).
#include "report.hpp"

namespace delaylab::reports {

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

namespace {

bool is_digit(const std::string& s, std::size_t i) { return i < s.size() && s[i] >= '0' && s[i] <= '9'; }

// The length of the number that starts at s[i], 0 if none does: digits with
// an optional sign (+, -, − or ±), decimal part and exponent, as
// [sign]\d+(\.\d+)?(e[-+]?\d+)?
std::size_t number_at(const std::string& s, std::size_t i) {
  std::size_t j = i;
  if (s[j] == '+' || s[j] == '-')
    j += 1;
  else if (s.compare(j, 3, "\xE2\x88\x92") == 0)  // −
    j += 3;
  else if (s.compare(j, 2, "\xC2\xB1") == 0)  // ±
    j += 2;
  if (!is_digit(s, j)) return 0;
  while (is_digit(s, j)) ++j;
  if (j < s.size() && s[j] == '.' && is_digit(s, j + 1)) {
    j += 1;
    while (is_digit(s, j)) ++j;
  }
  if (j < s.size() && s[j] == 'e') {
    std::size_t k = j + 1;
    if (k < s.size() && (s[k] == '+' || s[k] == '-')) ++k;
    if (is_digit(s, k)) {
      j = k;
      while (is_digit(s, j)) ++j;
    }
  }
  return j - i;
}

}  // namespace

std::string html_numbers(const std::string& s) {
  std::string out;
  std::size_t at = 0;  // the text before the next number starts here
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = number_at(s, i);
    if (n == 0) {
      ++i;
      continue;
    }
    out += html_escape(s.substr(at, i - at)) + "<span class=n>" + html_escape(s.substr(i, n)) + "</span>";
    i += n;
    at = i;
  }
  return out + html_escape(s.substr(at));
}

}  // namespace delaylab::reports
