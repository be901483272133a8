// test_bad_extra — a predictor that is ŷ(t+i|t) = y(t) (like `none`) with two
// extra signals, `first` and `second`: `first` is NaN from sample
// `first_at`, `second` from `second_at` (never when < 0), ŷ(t+d|t) is NaN at
// sample `yhat_at`, and it throws at sample `throw_at`. For the tests of the
// engine: the extra signals feed nothing in the loop and are tested a block
// at a time; the first bad one must still end the run at its own sample,
// before a later failure.
#include <delaylab/plugin.hpp>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace {
using namespace delaylab;

class BadExtra final : public Predictor {
 public:
  static constexpr PluginInfo info{"test_bad_extra", "0.0.1", "test plugin: extra signals that turn NaN"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("first_at", -1).at_least(-1).describe("first sample of a NaN `first`"),
            ParamDecl::integer("second_at", -1).at_least(-1).describe("first sample of a NaN `second`"),
            ParamDecl::integer("yhat_at", -1).at_least(-1).describe("sample of a NaN ŷ(t+d|t)"),
            ParamDecl::integer("throw_at", -1).at_least(-1).describe("sample of a throw")};
  }
  explicit BadExtra(const BuildContext& ctx)
      : Predictor(ctx.model->delay, {"first", "second"}),
        first_at_(static_cast<long>(ctx.params.integer("first_at"))),
        second_at_(static_cast<long>(ctx.params.integer("second_at"))),
        yhat_at_(static_cast<long>(ctx.params.integer("yhat_at"))),
        throw_at_(static_cast<long>(ctx.params.integer("throw_at"))) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    if (t_ == throw_at_) throw std::runtime_error("test_bad_extra: deliberate failure at t = " + std::to_string(t_));
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    std::fill(yhat.begin(), yhat.end(), y);
    if (t_ == yhat_at_) yhat.back() = nan;
    extra[0] = first_at_ >= 0 && t_ >= first_at_ ? nan : 1.0;
    extra[1] = second_at_ >= 0 && t_ >= second_at_ ? nan : 2.0;
  }
  void do_advance(double) override { ++t_; }

 private:
  long first_at_, second_at_, yhat_at_, throw_at_, t_ = 0;
};
}  // namespace

DELAYLAB_PLUGIN(BadExtra)
