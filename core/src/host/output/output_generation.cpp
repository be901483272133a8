#include "output_generation.hpp"
#include "utf8.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <optional>
#include <set>
#include <vector>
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

// The path as an absolute one. A relative path needs the working folder, and
// one that has been deleted (getcwd fails with ENOENT) would otherwise turn
// into a relative path whose parents never reach an existing folder.
fs::path absolute_path(const fs::path& p, const std::string& at) {
  if (p.is_absolute()) return p;
  std::error_code ec;
  fs::path cwd = fs::current_path(ec);
  if (ec || !cwd.is_absolute())
    throw ConfigError(at + (ec.value() == ENOENT ? working_folder_gone
                                                 : "cannot read the working folder: " + ec.message()));
  return cwd / p;
}

// The entries of a generation, relative to its folder, a folder's with a
// trailing '/'; what the marker lists (see the header).
std::vector<std::string> generation_entries(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    if (rel == output_marker) continue;
    out.push_back(it->symlink_status(ec).type() == fs::file_type::directory ? rel + "/" : rel);
  }
  if (ec) throw ConfigError(dir.string() + ": cannot list the outputs: " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

// The marker's list of entries, when `dir` holds a marker of this format.
std::optional<std::set<std::string>> marker_entries(const fs::path& dir) {
  const fs::path file = dir / output_marker;
  const int fd = ::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return std::nullopt;
  struct stat st {};
  std::string text;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size < (64 << 20)) {
    text.resize(static_cast<std::size_t>(st.st_size));
    if (::pread(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) text.clear();
  }
  ::close(fd);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || j.value("format", "") != output_marker_format || !j.contains("files") || !j["files"].is_array())
    return std::nullopt;
  std::set<std::string> out;
  for (const auto& f : j["files"])
    if (f.is_string()) out.insert(f.get<std::string>());
  return out;
}

// What in `dir` delaylab did not write (as the marker lists it), relative
// to it, each folder once (not what is below it); all of it without a
// marker of this format. Empty: the folder may be replaced as a whole.
std::vector<std::string> foreign_entries(const fs::path& dir, bool& has_marker) {
  const auto listed = marker_entries(dir);
  has_marker = listed.has_value();
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    const fs::file_type type = it->symlink_status(ec).type();  // a link is neither
    const bool folder = type == fs::file_type::directory, regular = type == fs::file_type::regular;
    if (rel == output_marker && regular && listed) continue;
    if (listed && (folder ? listed->count(rel + "/") : regular && listed->count(rel))) continue;
    out.push_back(folder ? rel + "/" : rel);
    if (folder) it.disable_recursion_pending();  // named once, as a whole
  }
  if (ec) out.push_back("(" + dir.string() + " cannot be read to the end: " + ec.message() + ")");
  std::sort(out.begin(), out.end());
  return out;
}

// Refuses (ConfigError) to replace or remove `dir` when it holds anything
// that delaylab did not write.
void check_replaceable(const fs::path& dir, const std::string& at, const std::string& as) {
  bool has_marker = false;
  const std::vector<std::string> foreign = foreign_entries(dir, has_marker);
  if (foreign.empty()) return;
  std::string names;
  for (std::size_t i = 0; i < foreign.size() && i < 10; ++i) names += (i ? ", " : "") + foreign[i];
  if (foreign.size() > 10) names += ", … (" + std::to_string(foreign.size()) + " in all)";
  throw ConfigError(at + as + (has_marker ? " holds files that delaylab did not write" :
                               " is not delaylab's output folder (it has no " + std::string(output_marker) +
                               " marker listing its files; an earlier delaylab's outputs have none either)") +
                    ", and the outputs replace the folder as a whole: these would be lost: " + names +
                    "; name a new folder (--out), or move those files away (or, if all of it is outputs you no "
                    "longer need, remove the folder yourself)");
}

// A leftover beside the target (.NAME.partial, .swap, .old) is delaylab's
// only as a real folder: a symbolic link or a file there was planted, and
// is neither followed nor removed.
void check_leftover(const fs::path& p, const std::string& at) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(p, ec);
  if (!fs::exists(st) || fs::is_directory(st)) return;
  throw ConfigError(at + p.string() + " is " + (fs::is_symlink(st) ? "a symbolic link" : "not a folder") +
                    ", and delaylab only ever makes a folder there; remove it (delaylab neither follows nor "
                    "removes it)");
}

void remove_tree(const fs::path& p, const fs::path& shown) {
  std::error_code ec;
  fs::remove_all(p, ec);
  if (ec) throw ConfigError(shown.string() + ": cannot remove " + p.string() + ", left by an earlier run: " + ec.message());
}

// Removes a generation with its marker last, so that one a kill interrupted
// still holds only what its marker lists, and the next writer may finish it.
void remove_generation(const fs::path& dir, std::error_code& ec) {
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().filename() != output_marker) entries.push_back(e.path());
  for (const fs::path& e : entries)
    if (fs::remove_all(e, ec); ec) return;
  fs::remove_all(dir, ec);
}

// Opens (or creates) the lock file without following a link, and only a
// regular file of its own: a planted link, a hard link to another file, a
// FIFO or a device is refused, never truncated or written.
int open_lock_file(const fs::path& lock_file, const std::string& at) {
  const int fd = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK, 0644);
  if (fd < 0) {
    const int e = errno;
    if (e == ELOOP)
      throw ConfigError(at + "the lock file " + lock_file.string() +
                        " is a symbolic link, which delaylab never makes; remove it (it is not followed)");
    throw ConfigError(at + "cannot write in " + lock_file.parent_path().string() + " (its lock file " +
                      lock_file.filename().string() + "): " + errno_text(e));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_nlink != 1) {
    ::close(fd);
    throw ConfigError(at + "the lock file " + lock_file.string() + " is " +
                      (S_ISREG(st.st_mode) ? "a hard link to another file" : "not a regular file") +
                      ", which delaylab never makes; remove it (it is left as it is)");
  }
  return fd;
}

}  // namespace

OutputGeneration::OutputGeneration(const fs::path& target, const std::string& what, bool resume)
    : shown_(target), what_(what) {
  const std::string at = shown_.string() + ": ";
  std::error_code ec;
  target_ = fs::weakly_canonical(absolute_path(target, at), ec);
  if (ec || !target_.is_absolute()) throw ConfigError(at + "cannot resolve the output folder: " + ec.message());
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
  lock_file_ = parent / ("." + name + ".lock");

  // The nearest part of the path that exists must be a folder on a real file
  // system (the root always exists: the walk up ends there).
  fs::path existing = target_;
  while (!exists_no_follow(existing) && existing != existing.parent_path()) existing = existing.parent_path();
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
    check_replaceable(target_, at, "the folder");
  }

  fs::create_directories(parent, ec);
  if (ec) throw ConfigError(at + "cannot create the folder " + parent.string() + ": " + ec.message());
  // A finished writer removes the lock file while it holds the lock: a lock
  // taken on a file that is no longer (or no longer the one) at that name
  // is dropped and taken again; a few times at most, as each try is a
  // writer that finished in between.
  for (int attempt = 0;; ++attempt) {
    lock_fd_ = open_lock_file(lock_file_, at);
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      char pid[32] = {};
      const ssize_t n = ::pread(lock_fd_, pid, sizeof pid - 1, 0);
      ::close(lock_fd_);
      lock_fd_ = -1;
      if (e == EWOULDBLOCK)
        throw ConfigError(at + "another delaylab process" + (n > 0 ? " (pid " + std::string(pid, std::size_t(n)) + ")" : "") +
                          " is writing this output folder; wait until it ends, or pass another --out");
      throw ConfigError(at + "cannot lock " + lock_file_.string() + ": " + errno_text(e));
    }
    struct stat held {}, named {};
    if (::fstat(lock_fd_, &held) == 0 && ::lstat(lock_file_.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
        held.st_ino == named.st_ino)
      break;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (attempt == 20)
      throw ConfigError(at + "the lock file " + lock_file_.string() +
                        " keeps being replaced; is another program removing it?");
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
    // the pid is for the message above only
  }

  try {
    for (const fs::path& p : {staging_, swap_, old_}) check_leftover(p, at);
    // A commit killed between its two renames (no RENAME_EXCHANGE): finish it.
    if (!exists_no_follow(target_) && fs::is_directory(fs::symlink_status(swap_, ec))) {
      check_replaceable(swap_, at, swap_.string());
      fs::rename(swap_, target_, ec);
      if (ec) throw ConfigError(at + "cannot rename " + swap_.string() + " into place: " + ec.message());
    }
    // replaced generations, each as delaylab listed it
    for (const fs::path& p : {swap_, old_})
      if (exists_no_follow(p)) {
        check_replaceable(p, at, p.string());
        remove_generation(p, ec);
        if (ec) throw ConfigError(at + "cannot remove " + p.string() + ", left by an earlier run: " + ec.message());
      }
    if (resume && fs::is_directory(fs::symlink_status(staging_, ec))) {
      // its store is opened and written again: a link planted in it (as the
      // store, or as a journal SQLite would create) is refused, not followed
      for (const auto& e : fs::directory_iterator(staging_, ec))
        if (e.is_symlink(ec))
          throw ConfigError(at + "cannot resume: " + e.path().string() +
                            " is a symbolic link, which delaylab never makes; remove it");
      resumed_ = true;  // a killed run's unfinished generation, continued
      return;
    }
    remove_tree(staging_, shown_);  // a killed run's unfinished generation
    if (!fs::create_directory(staging_, ec) || ec)
      throw ConfigError(at + "cannot create the staging folder " + staging_.string() + ": " +
                        (ec ? ec.message() : std::string("it exists")));
  } catch (...) {
    release_lock();
    throw;
  }
}

void OutputGeneration::release_lock() noexcept {
  if (lock_fd_ < 0) return;
  // removed while held: a writer that opened it meanwhile finds, once it
  // has the lock, that the name is no longer its file, and opens it again
  ::unlink(lock_file_.c_str());
  ::close(lock_fd_);
  lock_fd_ = -1;
}

OutputGeneration::~OutputGeneration() {
  if (!committed_ && !keep_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
  release_lock();
}

void OutputGeneration::commit() {
  const std::string at = shown_.string() + ": ";
  {
    // what this generation holds: the next writer replaces the folder only if it holds nothing else
    const nlohmann::json marker = {{"format", output_marker_format}, {"tool", "delaylab"},
                                   {"version", version_string},      {"what", what_},
                                   {"files", generation_entries(staging_)}};
    const fs::path file = staging_ / output_marker;
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    const std::string text = marker.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    const bool written = fd >= 0 && ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    if (fd >= 0) ::close(fd);
    if (!written) throw ConfigError(at + "cannot write " + file.string() + (fd < 0 ? ": " + errno_text(errno) : ""));
  }
  std::error_code ec;
  // the folder may have changed since the run began: what is in it now decides
  if (exists_no_follow(target_)) try {
      check_replaceable(target_, at, "the folder");
    } catch (const ConfigError& e) {
      if (!keep_) throw;
      throw ConfigError(std::string(e.what()) + "; this run's results are kept in " + staging_.string() +
                        ": once those files are moved away, the same command with --resume puts them in place "
                        "without running again");
    }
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
  // The replaced generation, if it still holds only what delaylab wrote
  // (a file put in during the swap stays, and the next writer names it);
  // what a failure leaves, the next run removes.
  for (const fs::path& p : {swap_, old_}) {
    bool has_marker = false;
    if (exists_no_follow(p) && foreign_entries(p, has_marker).empty()) remove_generation(p, ec);
  }
  release_lock();
}

}  // namespace delaylab
