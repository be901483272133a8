// Files written atomically: to a temporary name beside the target, renamed
// over it by commit(). Destroyed without commit(), it removes the temporary,
// so nothing half-written is ever left behind.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

namespace delaylab {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() noexcept { return out_; }
  void commit();  // throws Error when the write or the rename fails

 private:
  std::filesystem::path target_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// Writes `text` to `file` atomically.
void write_file_atomically(const std::filesystem::path& file, const std::string& text);

}  // namespace delaylab
