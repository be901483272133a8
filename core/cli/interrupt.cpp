#include "interrupt.hpp"

#include <csignal>

namespace delaylab::cli {

namespace {

std::atomic<bool> stop{false};
std::atomic<int> stop_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler may only touch lock-free atomics");

extern "C" void on_stop_signal(int signal) {
  stop_signal.store(signal, std::memory_order_relaxed);
  stop.store(true, std::memory_order_release);
}

}  // namespace

void install_interrupt_handlers() {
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

Interrupted::Interrupted(int signal)
    : signal_(signal),
      message_(std::string("stopped by ") + (signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "a signal") +
               ": no new runs were started, and the output folder is as it was") {}

void throw_if_interrupted() {
  if (stop.load(std::memory_order_acquire)) throw Interrupted(stop_signal.load(std::memory_order_relaxed));
}

}  // namespace delaylab::cli
