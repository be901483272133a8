// test_nan_at — a disturbance that returns NaN at sample `at` (never when
// at < 0) and ξ(t) = 0 otherwise. For the tests of the grid runner: the run
// must end as non_finite, naming the signal (xi) and this plugin.
#include <delaylab/plugin.hpp>

#include <limits>

namespace {
using namespace delaylab;

class NanAt final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_nan_at", "0.0.1", "test plugin: ξ(t) is NaN at sample `at`"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("at", -1).at_least(-1).in_unit("samples").describe("sample of the NaN; -1: never")};
  }
  explicit NanAt(const BuildContext& ctx) : at_(static_cast<long>(ctx.params.integer("at"))) {}

 protected:
  void do_values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); ++i)
      out[i] = t0 + static_cast<long>(i) == at_ ? std::numeric_limits<double>::quiet_NaN() : 0.0;
  }

 private:
  long at_;
};
}  // namespace

DELAYLAB_PLUGIN(NanAt)
