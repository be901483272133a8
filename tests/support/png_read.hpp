// Decoding the PNGs we write, for tests: libpng's simplified reader (a decoder
// path separate from our encoder's), into the 8-bit BGR cv::Mat that the
// drawing code renders, so a decoded file compares with render() directly.
#pragma once

#include <opencv2/core.hpp>
#include <png.h>

#include <filesystem>
#include <string>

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

}  // namespace delaylab::test
