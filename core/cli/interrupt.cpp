#include "interrupt.hpp"

#include <chrono>
#include <csignal>
#include <cstring>
#include <string>
#include <semaphore.h>
#include <thread>
#include <unistd.h>

namespace delaylab::cli {

namespace {

std::atomic<bool> stop{false};
std::atomic<int> stop_signal{0};
std::atomic<bool> committed{false};  // the output folder holds this run's generation
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler may only touch lock-free atomics");

// Posted by the handler (sem_post is async-signal-safe) for the watchdog.
sem_t stop_posted;

extern "C" void on_stop_signal(int signal) {
  stop_signal.store(signal, std::memory_order_relaxed);
  stop.store(true, std::memory_order_release);
  ::sem_post(&stop_posted);
}

// A signal ends the process within a second, whatever it is doing: the
// clean stop (no new runs, the staging folder removed or kept) has
// stop_grace to finish, after which the process ends as SIGKILL would have
// ended it, which the output folder is built to survive (output_generation.hpp).
constexpr auto stop_grace = std::chrono::milliseconds(800);

void watchdog() {
  while (::sem_wait(&stop_posted) != 0) {
  }
  std::this_thread::sleep_for(stop_grace);
  const int signal = stop_signal.load(std::memory_order_relaxed);
  if (committed.load(std::memory_order_acquire)) {
    // the signal came too late to stop the run: the folder holds its
    // outputs, so the process ends by the signal, as it would with no handler
    ::signal(signal, SIG_DFL);
    ::raise(signal);
  }
  const char* name = signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "a signal";
  const char* text = ": it did not stop cleanly within 0.8 s and ended at once; the output folder is as it was, and "
                     "the next run clears what this one left beside it\n";
  std::string line = std::string("delaylab: stopped by ") + name + text;
  (void)!::write(2, line.data(), line.size());
  ::_exit(128 + signal);
}

}  // namespace

void install_interrupt_handlers() {
  ::sem_init(&stop_posted, 0, 0);
  std::thread(watchdog).detach();
  for (const int signal : {SIGINT, SIGTERM}) {
    struct sigaction old {};
    if (::sigaction(signal, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND | SA_RESTART;  // a second signal: the default action, at once
    ::sigaction(signal, &sa, nullptr);
  }
}

const std::atomic<bool>& interrupt_flag() noexcept { return stop; }

void outputs_committed() noexcept {
  committed.store(true, std::memory_order_release);
  for (const int signal : {SIGINT, SIGTERM}) {
    struct sigaction now {};
    if (::sigaction(signal, nullptr, &now) == 0 && now.sa_handler == on_stop_signal) ::signal(signal, SIG_DFL);
  }
}

Interrupted::Interrupted(int signal)
    : signal_(signal),
      message_(std::string("stopped by ") + (signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "a signal") +
               ": no new runs were started, and the output folder is as it was") {}

void throw_if_interrupted() {
  if (stop.load(std::memory_order_acquire)) throw Interrupted(stop_signal.load(std::memory_order_relaxed));
}

}  // namespace delaylab::cli
