// An output folder that holds one generation of outputs, complete or
// untouched: `delaylab run` and `delaylab suite` build their outputs in a
// staging folder beside the target and swap it in as a whole at the end.
//
// For a target folder PARENT/NAME, everything lives in PARENT:
//
//   NAME/           the current generation: the last run that finished. It
//                   holds the marker file .delaylab-output, which carries a
//                   format tag and lists every file and folder of the
//                   generation: delaylab replaces NAME only while it holds
//                   nothing else.
//   .NAME.lock      the lock file: a process holds flock(LOCK_EX) on it from
//                   before it touches anything below until it has committed
//                   or discarded, and removes it while it still holds it. A
//                   second process is refused; the kernel drops the lock of
//                   a process that dies, so it never sticks (a killed
//                   process's file stays, and the next writer takes it). It
//                   is opened without following a link, and only a regular
//                   file with one name is used: a planted link (or hard
//                   link) is refused, never written through.
//   .NAME.partial/  the generation being built, and only ever an unfinished
//                   one: a run writes every output here, its result store
//                   (results.sqlite, result_store.hpp) first. A run killed
//                   before it committed leaves it behind, and so does a run
//                   stopped by SIGINT or SIGTERM once its store holds
//                   results (keep_staging()). A plain run removes it and
//                   starts afresh; `--resume` keeps it (resume = true) and
//                   continues the killed run's store.
//   .NAME.swap/     a finished generation on its way in; after the swap it
//                   holds the replaced one, which is then removed. Never
//                   resumable: the next run removes it (or, if NAME is
//                   missing, puts it in place as NAME: a commit that was
//                   killed between its two renames, see below).
//
// commit(): write the marker into .NAME.partial, rename it to .NAME.swap,
// then exchange .NAME.swap and NAME in one step (renameat2 RENAME_EXCHANGE),
// or rename it to NAME when there is no NAME yet, and remove .NAME.swap. A
// file system without RENAME_EXCHANGE gets two renames (NAME to .NAME.swap's
// sibling .NAME.old, .NAME.swap to NAME): between them NAME is missing, never
// mixed. A reader who wants files of one generation opens NAME once (a
// folder descriptor) and reads relative to it: a swap never changes what an
// open folder holds.
//
// Only a folder that delaylab wrote is ever replaced: an empty one, or one
// whose marker (of this format) lists everything in it. A folder without
// one (a user's, or an earlier delaylab's outputs, which had no list) or
// with anything the marker does not list is refused, naming what would be
// lost, both when the writer starts and again just before its commit; so
// `--out ~/papers` cannot delete a user's files. A leftover .NAME.partial,
// .swap or .old that is a link or a file (delaylab only makes folders
// there) is refused too, and a replaced generation is removed only while it
// holds what its marker lists.
//
// Kills at any moment (SIGKILL included) leave NAME with the previous or
// the new generation; fsync is not called, so a power loss may not. Every
// failure here is a ConfigError naming the folder and what to do (exit 2):
// a target that is a file, lies under a file, lies on /proc or /sys, cannot
// be written, is being written by another process, or is relative to a
// working folder that has been deleted.
#pragma once

#include "output_name.hpp"

#include <filesystem>
#include <string>
#include <string_view>

namespace delaylab {

class OutputGeneration {
 public:
  // Checks `target`, takes its lock, clears what killed runs left (see
  // above) and makes an empty staging folder. `what` goes into the marker
  // ("run smith-pi", "suite walgama1989"). With `resume`, an existing
  // staging folder is kept as it is (resumed() tells).
  OutputGeneration(const std::filesystem::path& target, const std::string& what, bool resume = false);
  // Without commit(): removes the staging folder, unless keep_staging()
  // was called; the target is untouched.
  ~OutputGeneration();
  OutputGeneration(const OutputGeneration&) = delete;
  OutputGeneration& operator=(const OutputGeneration&) = delete;

  // Where the new generation's files go (PARENT/.NAME.partial).
  const std::filesystem::path& staging() const noexcept { return staging_; }
  // The folder as the user named it.
  const std::filesystem::path& target() const noexcept { return shown_; }
  // Whether the staging folder is a killed run's, kept for --resume.
  bool resumed() const noexcept { return resumed_; }
  // Leave the staging folder for a later --resume if there is no commit().
  void keep_staging() noexcept { keep_ = true; }

  // Swaps the staging folder in as the target and removes the replaced
  // generation; throws ConfigError when a rename fails.
  void commit();

 private:
  std::filesystem::path shown_;    // as given, for messages
  std::filesystem::path target_;   // absolute, symlinks of existing parts resolved
  std::filesystem::path staging_, swap_, old_, lock_file_;
  std::string what_;
  int lock_fd_ = -1;
  void release_lock() noexcept;
  bool committed_ = false, resumed_ = false, keep_ = false;
};

// The name of the marker file in every generation, and the format tag it
// carries (its member "format"); its member "files" lists every entry of the
// generation (folders with a trailing /).
inline constexpr const char* output_marker = ".delaylab-output";
inline constexpr const char* output_marker_format = "delaylab-output 2";

// What a path relative to a deleted working folder is refused with.
inline constexpr const char* working_folder_gone =
    "the working folder no longer exists (it was removed after this shell entered it); cd into a folder that "
    "exists, or give every path as an absolute one";

}  // namespace delaylab
