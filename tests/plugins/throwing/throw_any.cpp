// test_throw_any — a predictor that is ŷ(t+i|t) = y(t) (like `none`) and
// throws where `in` says: from its constructor ("constructor", after the
// first `builds_ok` builds of this process succeeded), from do_restart
// ("restart"), or from update at sample `at` ("update"). What it throws is
// `thrown`: the int 42 ("int"), a C string ("text"), or std::runtime_error
// ("std"). With `delay_offset`, it is built for d + delay_offset, not the
// design model's d. For the tests of the plugin boundary: anything a plugin throws,
// std::exception or not, fails its run with a message naming the plugin,
// never the program.
#include <delaylab/plugin.hpp>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>

namespace {
using namespace delaylab;

std::atomic<long> builds{0};

[[noreturn]] void throw_as(const std::string& thrown, const std::string& where) {
  if (thrown == "int") throw 42;
  if (thrown == "text") throw "test_throw_any: a C string";
  throw std::runtime_error("test_throw_any: deliberate failure in " + where);
}

class ThrowAny final : public Predictor {
 public:
  static constexpr PluginInfo info{"test_throw_any", "0.0.1", "test plugin: throws anything, anywhere"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::string("in", "update", {"constructor", "restart", "update", "nowhere"}).describe("where it throws"),
            ParamDecl::string("thrown", "int", {"int", "text", "std"}).describe("what it throws"),
            ParamDecl::integer("at", 5).at_least(0).in_unit("samples").describe("sample of the throw from update"),
            ParamDecl::integer("builds_ok", 1).at_least(0).describe("builds that succeed before the constructor throws"),
            ParamDecl::integer("delay_offset", 0).range(0, 10).describe("built for d + delay_offset")};
  }
  explicit ThrowAny(const BuildContext& ctx)
      : Predictor(ctx.model->delay + static_cast<int>(ctx.params.integer("delay_offset")), {}),
        in_(ctx.params.string("in")),
        thrown_(ctx.params.string("thrown")),
        at_(static_cast<long>(ctx.params.integer("at"))) {
    if (in_ == "constructor" && builds.fetch_add(1) >= ctx.params.integer("builds_ok")) throw_as(thrown_, "the constructor");
  }

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    if (in_ == "update" && t_ == at_) throw_as(thrown_, "update");
    std::fill(yhat.begin(), yhat.end(), y);
  }
  void do_advance(double) override { ++t_; }
  bool do_restart(const RandomStream&) override {
    if (in_ == "restart") throw_as(thrown_, "restart");
    t_ = 0;
    return true;
  }

 private:
  std::string in_, thrown_;
  long at_, t_ = 0;
};
}  // namespace

DELAYLAB_PLUGIN(ThrowAny)
