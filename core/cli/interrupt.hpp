// SIGINT and SIGTERM stop a run cleanly. The handler only records the
// signal; the grid starts no new run (its workers finish the run they are
// in), the staging folder is removed (or, once a run's result store holds
// results, kept for --resume), the previous outputs stay as they were, and
// the process exits with 128 + the signal (130, 143). A second
// signal ends the process at once (the handler resets itself), and so does
// the first if the clean stop takes longer than 0.8 s (a long exact
// analysis, a plot being drawn): a signal always ends the process within a
// second. What that leaves behind, the next run cleans up (see
// output_generation.hpp).
#pragma once

#include <atomic>
#include <exception>
#include <string>

namespace delaylab::cli {

// Installs the handlers; a signal the process was started with ignored
// (a background job's SIGINT) stays ignored.
void install_interrupt_handlers();

// Set once SIGINT or SIGTERM arrived (for RunnerOptions::stop).
const std::atomic<bool>& interrupt_flag() noexcept;

class Interrupted : public std::exception {
 public:
  explicit Interrupted(int signal);
  const char* what() const noexcept override { return message_.c_str(); }
  int exit_code() const noexcept { return 128 + signal_; }

 private:
  int signal_;
  std::string message_;
};

// Throws Interrupted when a signal arrived.
void throw_if_interrupted();

// Called once the output folder holds this run's generation: a signal can no
// longer leave the folder "as it was", so from here on SIGINT and SIGTERM end
// the process by the signal (a signal that arrived just before, and did not
// stop the run within the grace time, does the same).
void outputs_committed() noexcept;

}  // namespace delaylab::cli
