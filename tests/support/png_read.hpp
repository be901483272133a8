// Decoding the PNGs we write, for tests: libpng's simplified reader (a decoder
// path separate from our encoder's), into the 8-bit BGR cv::Mat that the
// drawing code renders, so a decoded file compares with render() directly.
#pragma once

#include <opencv2/core.hpp>
#include <png.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace delaylab::test {

// The image of a PNG file as 8-bit BGR (alpha, if any, composed on black);
// empty when the file cannot be read or decoded, with the reason in *error.
inline cv::Mat read_png(const std::filesystem::path& file, std::string* error = nullptr) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, file.c_str())) {
    if (error) *error = image.message;
    return {};
  }
  image.format = PNG_FORMAT_BGR;
  cv::Mat out(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC3);
  if (!png_image_finish_read(&image, nullptr, out.data, static_cast<png_int_32>(out.step[0]), nullptr)) {
    if (error) *error = image.message;
    png_image_free(&image);
    return {};
  }
  return out;
}

// The text of a PNG's uncompressed iTXt chunk with this keyword (the figures'
// layout, plot.hpp), read from the chunks directly; empty if there is none.
inline std::string read_png_itxt(const std::filesystem::path& file, const std::string& keyword) {
  std::ifstream in(file, std::ios::binary);
  const std::vector<unsigned char> b{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  auto be32 = [&](std::size_t i) {
    return std::uint32_t(b[i]) << 24 | std::uint32_t(b[i + 1]) << 16 | std::uint32_t(b[i + 2]) << 8 | b[i + 3];
  };
  for (std::size_t at = 8; at + 12 <= b.size();) {  // after the signature: length, type, data, CRC
    const std::size_t length = be32(at);
    if (at + 12 + length > b.size()) break;
    const std::string type(b.begin() + static_cast<long>(at) + 4, b.begin() + static_cast<long>(at) + 8);
    const std::string data(b.begin() + static_cast<long>(at) + 8, b.begin() + static_cast<long>(at + 8 + length));
    // iTXt: keyword NUL, compression flag, method, language NUL, translated keyword NUL, text
    if (type == "iTXt" && data.compare(0, keyword.size() + 1, keyword + '\0') == 0 &&
        data.size() > keyword.size() + 2 && data[keyword.size() + 1] == 0) {
      std::size_t i = keyword.size() + 3;
      i = data.find('\0', i) + 1;  // the language
      i = data.find('\0', i) + 1;  // the translated keyword
      return data.substr(i);
    }
    if (type == "IEND") break;
    at += 12 + length;
  }
  return {};
}

}  // namespace delaylab::test
