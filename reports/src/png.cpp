#include "delaylab/reports/heatmap.hpp"
#include "delaylab/reports/plot.hpp"

#include <png.h>
#include <zlib.h>  // Z_BEST_SPEED, Z_RLE (libpng-dev depends on zlib1g-dev)
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <system_error>
#include <csetjmp>
#include <cstring>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string_view>
#include <functional>
#include <new>
#include <thread>

namespace delaylab::reports {

namespace {

// Where libpng's callbacks write: the encoded bytes, and the message of the
// first error.
struct PngSink {
  std::vector<unsigned char>* bytes = nullptr;
  char error[200] = {};
};

void on_png_error(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngSink*>(png_get_error_ptr(png));
  std::strncpy(sink->error, message, sizeof sink->error - 1);
  png_longjmp(png, 1);
}

void on_png_warning(png_structp, png_const_charp) {}  // nothing we write can warn; stderr stays ours

void append_png_bytes(png_structp png, png_bytep data, png_size_t size) {
  auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
  bool out_of_memory = false;
  try {
    sink->bytes->insert(sink->bytes->end(), data, data + size);
  } catch (const std::bad_alloc&) {
    out_of_memory = true;  // png_error leaves by longjmp, which must not leave a catch block
  }
  if (out_of_memory) png_error(png, "out of memory");
}

// Encodes 8-bit rows of 1 (grey), 3 (BGR) or 4 (BGRA) channels into
// sink.bytes; false with sink.error set on failure. libpng reports errors
// by longjmp back into this frame, so nothing here has a destructor.
// The settings are a fast encoder's (OpenCV's defaults): the SUB filter and
// zlib's fastest level with run-length matching suit plots of flat colour.
bool encode_rows(png_bytep* rows, png_uint_32 width, png_uint_32 height, int channels, const std::string& layout,
                 PngSink& sink) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (png == nullptr) {
    std::strncpy(sink.error, "out of memory", sizeof sink.error - 1);
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    std::strncpy(sink.error, "out of memory", sizeof sink.error - 1);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &sink, append_png_bytes, nullptr);
  const int color_type = channels == 1 ? PNG_COLOR_TYPE_GRAY
                         : channels == 3 ? PNG_COLOR_TYPE_RGB
                                         : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, width, height, 8, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(png, Z_BEST_SPEED);
  png_set_compression_strategy(png, Z_RLE);
  // the figure's layout (plot.hpp), UTF-8 text before the image data
  png_text text{};
  if (!layout.empty()) {
    text.compression = PNG_ITXT_COMPRESSION_NONE;
    text.key = const_cast<png_charp>(layout_png_keyword);
    text.text = const_cast<png_charp>(layout.c_str());
    text.itxt_length = layout.size();
    png_set_text(png, info, &text, 1);
  }
  png_write_info(png, info);
  if (channels > 1) png_set_bgr(png);  // OpenCV keeps blue first
  png_write_image(png, rows);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

std::vector<unsigned char> encode_png(const cv::Mat& image, const std::string& plot_name, const std::string& layout) {
  if (image.empty()) throw PlotError(plot_name, "cannot encode an empty image");
  if (image.depth() != CV_8U) throw PlotError(plot_name, "PNG output needs an 8-bit image");
  const int channels = image.channels();
  if (channels != 1 && channels != 3 && channels != 4)
    throw PlotError(plot_name, "PNG output needs 1, 3 or 4 channels, not " + std::to_string(channels));
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y) rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(image.ptr(y));
  std::vector<unsigned char> bytes;
  PngSink sink{&bytes};
  if (!encode_rows(rows.data(), static_cast<png_uint_32>(image.cols), static_cast<png_uint_32>(image.rows), channels,
                   layout, sink))
    throw PlotError(plot_name, std::string("PNG encoding failed: ") + sink.error);
  return bytes;
}

std::string read_layout_json(const std::filesystem::path& png) {
  // chunk by chunk, up to the image data: the layout is written before it, and
  // the image is most of the file (index.html reads every plot's layout)
  std::ifstream in(png, std::ios::binary | std::ios::ate);
  if (!in) return {};
  const std::uint64_t size = static_cast<std::uint64_t>(std::max<std::streamoff>(0, in.tellg()));
  in.seekg(0);
  auto be32 = [](const char* p) {
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 4; ++k) v = v << 8 | static_cast<unsigned char>(p[k]);
    return v;
  };
  // after the 8-byte signature, chunks of length, type, data and CRC
  const std::string key = std::string(layout_png_keyword) + '\0';
  std::string chunk;
  for (std::uint64_t at = 8; at + 12 <= size;) {
    char head[8];
    in.seekg(static_cast<std::streamoff>(at));
    if (!in.read(head, sizeof head)) break;
    const std::uint64_t length = be32(head);
    if (at + 12 + length > size) break;
    const std::string_view type(head + 4, 4);
    if (type == "IDAT" || type == "IEND") break;
    if (type == "iTXt") {
      chunk.resize(static_cast<std::size_t>(length));
      if (!in.read(chunk.data(), static_cast<std::streamsize>(length))) break;
      const std::string_view data(chunk);
      // iTXt: keyword NUL, compression flag (0) and method, language NUL, translated keyword NUL, text
      if (data.starts_with(key) && data.size() > key.size() + 2 && data[key.size()] == 0) {
        const std::size_t language = key.size() + 2;
        const std::size_t translated = data.find('\0', language);
        const std::size_t text = translated == std::string_view::npos ? translated : data.find('\0', translated + 1);
        if (text != std::string_view::npos) return std::string(data.substr(text + 1));
      }
    }
    at += 12 + length;
  }
  return {};
}

void write_png(const cv::Mat& image, const std::filesystem::path& path, const std::string& plot_name,
               const std::string& layout) {
  namespace fs = std::filesystem;
  const std::vector<unsigned char> bytes = encode_png(image, plot_name, layout);
  if (path.filename().empty()) throw PlotError(plot_name, "output path '" + path.string() + "' names no file");
  std::error_code ec;
  const fs::path dir = path.parent_path();
  if (!dir.empty()) {
    fs::create_directories(dir, ec);
    if (ec) throw PlotError(plot_name, "cannot create folder " + dir.string() + ": " + ec.message());
  }
  // A name unique to this process and call, in the target folder so that the
  // rename is atomic (same file system).
  static std::atomic<unsigned long> counter{0};
  const auto tid = std::hash<std::thread::id>{}(std::this_thread::get_id()) % 100000;
  const fs::path tmp = dir / ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                              std::to_string(tid) + "-" + std::to_string(counter++));
  auto fail = [&](const std::string& why) {
    fs::remove(tmp, ec);
    throw PlotError(plot_name, "cannot write " + path.string() + ": " + why);
  };
  {
    // a new file of our own: a link or a file planted at the name is neither followed nor removed
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0)
      throw PlotError(plot_name, "cannot write " + path.string() + ": cannot create temporary file " + tmp.string() +
                                     ": " + std::error_code(errno, std::generic_category()).message());
    ::close(fd);
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail("cannot create temporary file " + tmp.string());
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) fail("write to " + tmp.string() + " failed");
  }
  fs::rename(tmp, path, ec);
  if (ec) fail("rename from " + tmp.string() + " failed: " + ec.message());
}

}  // namespace delaylab::reports
