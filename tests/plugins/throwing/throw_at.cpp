// test_throw_at — a disturbance that throws std::runtime_error when asked for
// the block of samples holding `at` (never when at < 0), and is ξ(t) = 0
// otherwise. For the tests of the grid runner: a plugin exception must fail
// its run, not the grid. It does not restart: the engine builds it anew for
// every run.
#include <delaylab/plugin.hpp>

#include <stdexcept>
#include <string>

namespace {
using namespace delaylab;

class ThrowAt final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_throw_at", "0.0.1", "test plugin: throws std::runtime_error at sample `at`"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", -1).at_least(-1).in_unit("samples").describe("sample of the throw; -1: never")};
  }
  explicit ThrowAt(const BuildContext& ctx) : at_(static_cast<long>(ctx.params.integer("at"))) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    if (at_ >= t0 && at_ < t0 + static_cast<long>(out.size()))
      throw std::runtime_error("test_throw_at: deliberate failure at t = " + std::to_string(at_));
    for (double& v : out) v = 0.0;
  }

 private:
  long at_;
};
}  // namespace

DELAYLAB_PLUGIN(ThrowAt)
