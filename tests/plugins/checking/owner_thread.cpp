// test_owner_thread — a disturbance (ξ(t) = 0) that notes the thread that
// built it and counts, in delaylab_test_foreign_destructions(), the instances
// destroyed on another thread. For the tests of the grid runner: what a
// worker builds it must free itself, or the allocator hands that memory to
// the other thread's next plugins, beside the worker's own, and two threads
// share the cache lines they write every sample. It restarts, so a worker
// keeps one instance from run to run; each block of samples waits `sleep_us`
// microseconds, so that a short grid keeps every thread busy. With `meet`,
// the first thread's first run waits (up to 10 s) until another thread has
// started a run, so that a test sees both threads take part however loaded
// the machine is; delaylab_test_reset_meeting() starts a new meeting.
#include <delaylab/plugin.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace {
using namespace delaylab;

std::atomic<long> foreign_destructions{0};

struct Meeting {
  std::mutex m;
  std::condition_variable cv;
  std::thread::id first;  // the thread of the first run since the reset
  bool met = false;       // another thread has started a run since
} meeting;

void meet() {
  std::unique_lock<std::mutex> lock(meeting.m);
  if (meeting.met) return;
  const std::thread::id me = std::this_thread::get_id();
  if (meeting.first == std::thread::id{}) meeting.first = me;
  if (me != meeting.first) {
    meeting.met = true;
    meeting.cv.notify_all();
    return;
  }
  meeting.cv.wait_for(lock, std::chrono::seconds(10), [] { return meeting.met; });
}

class OwnerThread final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_owner_thread", "0.0.1",
                                   "test plugin: counts instances destroyed on another thread than their builder's"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("sleep_us", 0).at_least(0).in_unit("µs").describe("wait for each block of samples"),
            ParamDecl::boolean("meet", false).describe("the first run waits until another thread runs one")};
  }
  explicit OwnerThread(const BuildContext& ctx)
      : sleep_(ctx.params.integer("sleep_us")), meet_(ctx.params.boolean("meet")), pending_(meet_) {}
  ~OwnerThread() override {
    if (std::this_thread::get_id() != builder_) ++foreign_destructions;
  }

 protected:
  void do_values(long, std::span<double> out) override {
    if (pending_) {  // a run's first block: not at building, which a grid's preparation does too
      pending_ = false;
      meet();
    }
    if (sleep_.count() > 0) std::this_thread::sleep_for(sleep_);
    for (double& v : out) v = 0.0;
  }
  bool do_restart(const RandomStream&) override {
    pending_ = meet_;
    return true;
  }

 private:
  std::thread::id builder_ = std::this_thread::get_id();
  std::chrono::microseconds sleep_;
  bool meet_, pending_;
};
}  // namespace

DELAYLAB_PLUGIN(OwnerThread)

extern "C" __attribute__((visibility("default"))) long delaylab_test_foreign_destructions() {
  return foreign_destructions.load();
}

extern "C" __attribute__((visibility("default"))) void delaylab_test_reset_meeting() {
  std::lock_guard<std::mutex> lock(meeting.m);
  meeting.first = std::thread::id{};
  meeting.met = false;
}
