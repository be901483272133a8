// test_owner_thread — a disturbance (ξ(t) = 0) that notes the thread that
// built it and counts, in delaylab_test_foreign_destructions(), the instances
// destroyed on another thread. For the tests of the grid runner: what a
// worker builds it must free itself, or the allocator hands that memory to
// the other thread's next plugins, beside the worker's own, and two threads
// share the cache lines they write every sample. It restarts, so a worker
// keeps one instance from run to run; each block of samples waits `sleep_us`
// microseconds, so that a short grid keeps every thread busy.
#include <delaylab/plugin.hpp>

#include <atomic>
#include <chrono>
#include <thread>

namespace {
using namespace delaylab;

std::atomic<long> foreign_destructions{0};

class OwnerThread final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_owner_thread", "0.0.1",
                                   "test plugin: counts instances destroyed on another thread than their builder's"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("sleep_us", 0).at_least(0).in_unit("µs").describe("wait for each block of samples")};
  }
  explicit OwnerThread(const BuildContext& ctx) : sleep_(ctx.params.integer("sleep_us")) {}
  ~OwnerThread() override {
    if (std::this_thread::get_id() != builder_) ++foreign_destructions;
  }

 protected:
  void do_values(long, std::span<double> out) override {
    if (sleep_.count() > 0) std::this_thread::sleep_for(sleep_);
    for (double& v : out) v = 0.0;
  }
  bool do_restart(const RandomStream&) override { return true; }

 private:
  std::thread::id builder_ = std::this_thread::get_id();
  std::chrono::microseconds sleep_;
};
}  // namespace

DELAYLAB_PLUGIN(OwnerThread)

extern "C" __attribute__((visibility("default"))) long delaylab_test_foreign_destructions() {
  return foreign_destructions.load();
}
