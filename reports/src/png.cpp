#include "delaylab/reports/heatmap.hpp"
#include "delaylab/reports/plot.hpp"

#include "parallel.hpp"  // core/src/host/support, header-only

#include <tbb/task_arena.h>
#include <zlib.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <system_error>
#include <cstring>
#include <cstdint>
#include <fstream>
#include <string_view>
#include <functional>
#include <thread>

namespace delaylab::reports {

namespace {

// PNG (ISO/IEC 15948) written here rather than by libpng: libpng filters and
// compresses the rows on one thread, and its filter pass alone took a third
// as long as zlib did. The image is cut into bands of rows, each filtered and
// deflated on its own, in parallel, and the bands' streams joined into the
// one zlib stream of the image data, as pigz joins them: every band but the
// last ends on a byte boundary (Z_SYNC_FLUSH), and the checksum of the whole
// is combined from the bands' (adler32_combine). The bands are the same for
// any number of threads, so the bytes are too.
constexpr int band_rows = 64;
constexpr std::size_t idat_max = std::size_t{1} << 16;  // data bytes per IDAT chunk

void put32(std::vector<unsigned char>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<unsigned char>(v >> shift));
}

// A chunk: its length, type, data and the CRC-32 of type and data.
void put_chunk(std::vector<unsigned char>& out, const char (&type)[5], const unsigned char* data, std::size_t size) {
  put32(out, static_cast<std::uint32_t>(size));
  const std::size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  if (size > 0) out.insert(out.end(), data, data + size);
  const uLong crc = crc32_z(crc32(0L, Z_NULL, 0), out.data() + at, out.size() - at);
  put32(out, static_cast<std::uint32_t>(crc));
}

// One band's rows as PNG stores them: each row its filter type, 1 (Sub: each
// byte less the byte of the pixel to its left), then the filtered bytes, in
// RGB(A) order where OpenCV keeps blue first. Sub leaves runs of zeros
// wherever a row is flat, which zlib's run-length matching takes in long
// strides.
template <int C>
void filter_row(const unsigned char* in, unsigned char* out, int width) {
  // the channels in PNG's order: red, green, blue (and alpha) from OpenCV's blue, green, red (and alpha)
  constexpr int order[4] = {C == 1 ? 0 : 2, 1, 0, 3};
  unsigned char left[C] = {};
  for (int x = 0; x < width; ++x, in += C, out += C)
    for (int c = 0; c < C; ++c) {
      const unsigned char v = in[order[c]];
      out[c] = static_cast<unsigned char>(v - left[c]);
      left[c] = v;
    }
}

void filter_rows(const cv::Mat& image, int row0, int row1, std::vector<unsigned char>& out) {
  const int channels = image.channels(), width = image.cols;
  const std::size_t stride = 1 + static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  out.resize(stride * static_cast<std::size_t>(row1 - row0));
  for (int y = row0; y < row1; ++y) {
    unsigned char* o = out.data() + stride * static_cast<std::size_t>(y - row0);
    *o = 1;
    if (channels == 1) filter_row<1>(image.ptr(y), o + 1, width);
    else if (channels == 3) filter_row<3>(image.ptr(y), o + 1, width);
    else filter_row<4>(image.ptr(y), o + 1, width);
  }
}

// One band's filtered rows deflated (raw, without zlib's header and
// checksum: those are the whole image's), and their Adler-32.
struct Band {
  std::vector<unsigned char> deflated;
  uLong adler = 1;
  std::size_t size = 0;  // filtered bytes
  bool failed = false;
};

// A thread's raw deflate stream and output buffer, kept from band to band
// (reset, not made again): zlib's tables and a buffer the size of a band's
// bound are fresh pages for the kernel to clear each time they are made.
struct Deflater {
  z_stream z{};
  bool ready = false;
  std::vector<unsigned char> out;
  ~Deflater() {
    if (ready) deflateEnd(&z);
  }
  bool start() {
    if (ready) return deflateReset(&z) == Z_OK;
    // zlib's fastest level with run-length matching, as plots of flat colour suit
    return ready = deflateInit2(&z, Z_BEST_SPEED, Z_DEFLATED, -15, 8, Z_RLE) == Z_OK;
  }
};

void deflate_band(const cv::Mat& image, int row0, int row1, bool last, Band& band) {
  thread_local std::vector<unsigned char> rows;  // kept from band to band, as the Deflater
  thread_local Deflater d;
  filter_rows(image, row0, row1, rows);
  band.size = rows.size();
  band.adler = adler32_z(adler32(0L, Z_NULL, 0), rows.data(), rows.size());
  if (!d.start()) {
    band.failed = true;
    return;
  }
  z_stream& z = d.z;
  const std::size_t bound = deflateBound(&z, static_cast<uLong>(rows.size())) + 64;
  if (d.out.size() < bound) d.out.resize(bound);
  z.next_in = rows.data();
  z.avail_in = static_cast<uInt>(rows.size());
  const int flush = last ? Z_FINISH : Z_SYNC_FLUSH;
  for (std::size_t done = 0;;) {
    z.next_out = d.out.data() + done;
    z.avail_out = static_cast<uInt>(d.out.size() - done);
    const int status = deflate(&z, flush);
    done = d.out.size() - z.avail_out;
    if (status == Z_STREAM_ERROR) {
      band.failed = true;
      return;
    }
    // finished when all is in and zlib had room to spare (a flush that
    // filled the buffer may have more to write)
    if (last ? status == Z_STREAM_END : z.avail_in == 0 && z.avail_out > 0) {
      band.deflated.assign(d.out.begin(), d.out.begin() + static_cast<std::ptrdiff_t>(done));
      return;
    }
    d.out.resize(d.out.size() * 2);
  }
}

}  // namespace

std::vector<unsigned char> encode_png(const cv::Mat& image, const std::string& plot_name, const std::string& layout) {
  if (image.empty()) throw PlotError(plot_name, "cannot encode an empty image");
  if (image.depth() != CV_8U) throw PlotError(plot_name, "PNG output needs an 8-bit image");
  const int channels = image.channels();
  if (channels != 1 && channels != 3 && channels != 4)
    throw PlotError(plot_name, "PNG output needs 1, 3 or 4 channels, not " + std::to_string(channels));
  const std::size_t bands = static_cast<std::size_t>((image.rows + band_rows - 1) / band_rows);
  std::vector<Band> band(bands);
  // Isolated: a thread waiting here for the other bands takes only bands,
  // not another plot, whose drawing would reuse this thread's canvas (being
  // encoded here).
  tbb::this_task_arena::isolate([&] {
    parallel_for_each(std::size_t{0}, bands, [&](std::size_t b) {
      const int row0 = static_cast<int>(b) * band_rows;
      deflate_band(image, row0, std::min(image.rows, row0 + band_rows), b + 1 == bands, band[b]);
    });
  });
  std::size_t deflated = 0;
  for (const Band& b : band) {
    if (b.failed) throw PlotError(plot_name, "PNG encoding failed: zlib could not compress the image");
    deflated += b.deflated.size();
  }

  std::vector<unsigned char> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.reserve(deflated + layout.size() + 1024);
  // IHDR: width, height, bit depth 8, colour type (0 grey, 2 RGB, 6 RGBA), deflate, adaptive filtering, no interlace
  std::vector<unsigned char> header;
  put32(header, static_cast<std::uint32_t>(image.cols));
  put32(header, static_cast<std::uint32_t>(image.rows));
  const unsigned char colour_type = channels == 1 ? 0 : channels == 3 ? 2 : 6;
  header.insert(header.end(), {8, colour_type, 0, 0, 0});
  put_chunk(out, "IHDR", header.data(), header.size());
  // the figure's layout (plot.hpp), UTF-8 text before the image data: keyword,
  // NUL, not compressed (0, 0), no language tag, no translated keyword, text
  if (!layout.empty()) {
    std::vector<unsigned char> text(layout_png_keyword, layout_png_keyword + std::strlen(layout_png_keyword));
    text.insert(text.end(), {0, 0, 0, 0, 0});
    text.insert(text.end(), layout.begin(), layout.end());
    put_chunk(out, "iTXt", text.data(), text.size());
  }
  // the zlib stream: its header (deflate, 32 KB window, fastest level), the
  // bands, and the Adler-32 of all the filtered bytes
  std::vector<unsigned char> stream = {0x78, 0x01};
  stream.reserve(deflated + 6);
  uLong adler = band.front().adler;
  for (std::size_t b = 0; b < bands; ++b) {
    stream.insert(stream.end(), band[b].deflated.begin(), band[b].deflated.end());
    if (b > 0) adler = adler32_combine(adler, band[b].adler, static_cast<z_off_t>(band[b].size));
  }
  put32(stream, static_cast<std::uint32_t>(adler));
  for (std::size_t at = 0; at < stream.size(); at += idat_max)
    put_chunk(out, "IDAT", stream.data() + at, std::min(idat_max, stream.size() - at));
  put_chunk(out, "IEND", nullptr, 0);
  return out;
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
