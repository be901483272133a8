#include "delaylab/reports/heatmap.hpp"
#include "delaylab/reports/plot.hpp"

#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <functional>
#include <thread>

namespace delaylab::reports {

std::vector<unsigned char> encode_png(const cv::Mat& image, const std::string& plot_name) {
  if (image.empty()) throw PlotError(plot_name, "cannot encode an empty image");
  if (image.depth() != CV_8U) throw PlotError(plot_name, "PNG output needs an 8-bit image");
  std::vector<unsigned char> bytes;
  try {
    if (!cv::imencode(".png", image, bytes)) throw PlotError(plot_name, "PNG encoding failed");
  } catch (const cv::Exception& e) {
    throw PlotError(plot_name, std::string("PNG encoding failed: ") + e.what());
  }
  return bytes;
}

void write_png(const cv::Mat& image, const std::filesystem::path& path, const std::string& plot_name) {
  namespace fs = std::filesystem;
  const std::vector<unsigned char> bytes = encode_png(image, plot_name);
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
