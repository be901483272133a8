#include "atomic_file.hpp"

#include <delaylab/errors.hpp>

#include <atomic>
#include <cerrno>
#include <fcntl.h>
#include <system_error>
#include <unistd.h>

namespace delaylab {

namespace {
std::atomic<unsigned> temp_counter{0};
}

AtomicFile::AtomicFile(std::filesystem::path target) : target_(std::move(target)) {
  temp_ = target_;
  temp_ += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(temp_counter++);
  if (target_.has_parent_path()) std::filesystem::create_directories(target_.parent_path());
  // The temporary is a new file of our own: a link or a file planted at its
  // name is neither followed nor overwritten (O_EXCL fails on either).
  const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    temp_.clear();  // not ours: the destructor leaves it
    throw Error(target_.string() + ": cannot create its temporary file: " +
                std::error_code(e, std::generic_category()).message());
  }
  ::close(fd);
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw Error(target_.string() + ": cannot open for writing");
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::error_code ec;
    if (!temp_.empty()) std::filesystem::remove(temp_, ec);
  }
}

void AtomicFile::commit() {
  out_.flush();
  const bool good = out_.good();
  out_.close();
  if (!good) throw Error(target_.string() + ": write failed");
  std::error_code ec;
  std::filesystem::rename(temp_, target_, ec);
  if (ec) throw Error(target_.string() + ": cannot rename the finished file into place: " + ec.message());
  committed_ = true;
}

void write_file_atomically(const std::filesystem::path& file, const std::string& text) {
  AtomicFile f(file);
  f.stream() << text;
  f.commit();
}

}  // namespace delaylab
