#include "output_generation.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <linux/magic.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

namespace delaylab {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int e) { return std::error_code(e, std::generic_category()).message(); }

// File systems that are kernel interfaces, not places for files.
bool is_kernel_interface(const fs::path& p) {
  struct statfs s {};
  if (::statfs(p.c_str(), &s) != 0) return false;
  switch (static_cast<unsigned long>(s.f_type)) {
    case PROC_SUPER_MAGIC:
    case SYSFS_MAGIC:
    case CGROUP_SUPER_MAGIC:
    case CGROUP2_SUPER_MAGIC:
    case DEBUGFS_MAGIC:
    case TRACEFS_MAGIC:
    case SECURITYFS_MAGIC:
    case DEVPTS_SUPER_MAGIC:
      return true;
    default:
      return false;
  }
}

bool exists_no_follow(const fs::path& p) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(p, ec));
}

// What earlier versions of delaylab wrote, before the marker: reports and
// their data, traces/, a suite's experiment folders, and their temporaries.
bool holds_only_old_outputs(const fs::path& dir, int depth) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const auto st = e.symlink_status(ec);
    if (fs::is_directory(st)) {
      if (depth >= 2 || !holds_only_old_outputs(e.path(), depth + 1)) return false;
      continue;
    }
    if (!fs::is_regular_file(st)) return false;
    const std::string ext = e.path().extension().string();
    if (ext != ".csv" && ext != ".json" && ext != ".png" && ext != ".html" && ext != ".toml" &&
        name.find(".tmp-") == std::string::npos)
      return false;
  }
  return !ec;
}

// May delaylab replace this existing folder as a whole?
bool replaceable(const fs::path& dir) {
  std::error_code ec;
  if (exists_no_follow(dir / output_marker) || fs::is_empty(dir, ec)) return true;
  return (exists_no_follow(dir / "summary.json") || exists_no_follow(dir / "index.html")) &&
         holds_only_old_outputs(dir, 0);
}

void remove_tree(const fs::path& p, const fs::path& shown) {
  std::error_code ec;
  fs::remove_all(p, ec);
  if (ec) throw ConfigError(shown.string() + ": cannot remove " + p.string() + ", left by an earlier run: " + ec.message());
}

}  // namespace

std::string output_name_problem(std::string_view name) {
  if (name.empty()) return "it is empty";
  if (name.find_first_of("/\\") != std::string_view::npos) return "it contains a path separator (/ or \\)";
  for (const char c : name)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "it contains a control character";
  if (name == "." || name == "..") return "it is '" + std::string(name) + "'";
  if (name.front() == '.') return "it starts with a dot";
  if (name.size() > 100) return "it is longer than 100 bytes";
  return "";
}

OutputGeneration::OutputGeneration(const fs::path& target, const std::string& what, bool resume)
    : shown_(target), what_(what) {
  const std::string at = shown_.string() + ": ";
  std::error_code ec;
  target_ = fs::weakly_canonical(fs::absolute(target, ec), ec);
  if (ec) throw ConfigError(at + "cannot resolve the output folder: " + ec.message());
  if (!target_.has_filename()) target_ = target_.parent_path();  // a trailing /
  if (target_ == target_.root_path())
    throw ConfigError(at + "the output folder would be " + target_.string() + "; name a folder of its own (--out)");
  const std::string name = target_.filename().string();
  if (name.size() + std::strlen(".partial") + 1 > 255)
    throw ConfigError(at + "the output folder's name is longer than 245 bytes");
  const fs::path parent = target_.parent_path();
  staging_ = parent / ("." + name + ".partial");
  swap_ = parent / ("." + name + ".swap");
  old_ = parent / ("." + name + ".old");

  // The nearest part of the path that exists must be a folder on a real file system.
  fs::path existing = target_;
  while (!exists_no_follow(existing)) existing = existing.parent_path();
  if (!fs::is_directory(existing, ec)) {
    if (existing == target_)
      throw ConfigError(at + "exists and is not a folder; name a folder for the outputs (--out)");
    throw ConfigError(at + "lies under " + existing.string() + ", which is not a folder");
  }
  if (is_kernel_interface(existing))
    throw ConfigError(at + "lies on a kernel interface file system (" + existing.string() +
                      "), not a place for files; name a folder for the outputs (--out)");
  if (existing == target_) {
    struct stat here {}, up {};
    if (::stat(target_.c_str(), &here) == 0 && ::stat(parent.c_str(), &up) == 0 && here.st_dev != up.st_dev)
      throw ConfigError(at + "is a mount point, which cannot be swapped for a new generation; name a folder inside it");
  }

  if (existing == target_ && !replaceable(target_))
    throw ConfigError(at + "a folder delaylab did not write (it has no " + output_marker +
                      " file), and the outputs replace the folder as a whole; name a new folder, or empty this one");

  fs::create_directories(parent, ec);
  if (ec) throw ConfigError(at + "cannot create the folder " + parent.string() + ": " + ec.message());
  const fs::path lock_file = parent / ("." + name + ".lock");
  lock_fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    throw ConfigError(at + "cannot write in " + parent.string() + " (its lock file " + lock_file.filename().string() +
                      "): " + errno_text(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    char pid[32] = {};
    const ssize_t n = ::pread(lock_fd_, pid, sizeof pid - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (e == EWOULDBLOCK)
      throw ConfigError(at + "another delaylab process" + (n > 0 ? " (pid " + std::string(pid, std::size_t(n)) + ")" : "") +
                        " is writing this output folder; wait until it ends, or pass another --out");
    throw ConfigError(at + "cannot lock " + lock_file.string() + ": " + errno_text(e));
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
    // the pid is for the message above only
  }

  try {
    // A commit killed between its two renames (no RENAME_EXCHANGE): finish it.
    if (!exists_no_follow(target_) && fs::is_directory(fs::symlink_status(swap_, ec))) {
      fs::rename(swap_, target_, ec);
      if (ec) throw ConfigError(at + "cannot rename " + swap_.string() + " into place: " + ec.message());
    }
    remove_tree(swap_, shown_);
    remove_tree(old_, shown_);
    if (resume && fs::is_directory(fs::symlink_status(staging_, ec))) {
      resumed_ = true;  // a killed run's unfinished generation, continued
      return;
    }
    remove_tree(staging_, shown_);  // a killed run's unfinished generation
    if (!fs::create_directory(staging_, ec) || ec)
      throw ConfigError(at + "cannot create the staging folder " + staging_.string() + ": " +
                        (ec ? ec.message() : std::string("it exists")));
  } catch (...) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw;
  }
}

OutputGeneration::~OutputGeneration() {
  if (!committed_ && !keep_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock
}

void OutputGeneration::commit() {
  const std::string at = shown_.string() + ": ";
  {
    const nlohmann::json marker = {{"tool", "delaylab"}, {"version", version_string}, {"what", what_}};
    std::ofstream out(staging_ / output_marker, std::ios::binary | std::ios::trunc);
    out << marker.dump() << '\n';
    out.close();
    if (!out) throw ConfigError(at + "cannot write " + (staging_ / output_marker).string());
  }
  std::error_code ec;
  fs::rename(staging_, swap_, ec);
  if (ec) throw ConfigError(at + "cannot rename " + staging_.string() + " to " + swap_.string() + ": " + ec.message());
  if (!exists_no_follow(target_)) {
    fs::rename(swap_, target_, ec);
    if (ec) throw ConfigError(at + "cannot rename " + swap_.string() + " into place: " + ec.message());
  } else if (::renameat2(AT_FDCWD, swap_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
    const int e = errno;
    if (e != EINVAL && e != ENOSYS)
      throw ConfigError(at + "cannot swap " + swap_.string() + " into place: " + errno_text(e));
    // no atomic exchange here: the previous generation moves aside first
    fs::rename(target_, old_, ec);
    if (!ec) fs::rename(swap_, target_, ec);
    if (ec) throw ConfigError(at + "cannot rename " + swap_.string() + " into place: " + ec.message());
  }
  committed_ = true;
  // the replaced generation; what a failure leaves, the next run removes
  fs::remove_all(swap_, ec);
  fs::remove_all(old_, ec);
}

}  // namespace delaylab
