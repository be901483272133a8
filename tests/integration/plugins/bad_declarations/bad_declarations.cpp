// A predictor (ŷ(t+i|t) = y(t)) whose declarations are wrong in the way
// DELAYLAB_ITEST_DEFECT selects; built once per defect (CMakeLists.txt). The
// loader must refuse each at load, naming the plugin and the declaration,
// and the extra-signal defects when the experiment is resolved.
#include <delaylab/plugin.hpp>

#include <algorithm>
#include <string>
#include <vector>

#ifndef DELAYLAB_ITEST_DEFECT
#error "DELAYLAB_ITEST_DEFECT selects the defect"
#endif

namespace {
using namespace delaylab;

#define DEFECT(n) (DELAYLAB_ITEST_DEFECT == n)

class BadDeclarations final : public Predictor {
 public:
#if DEFECT(1)
  static constexpr PluginInfo info{"", "0.0.1", "test plugin: an empty name"};
#elif DEFECT(2)
  static constexpr PluginInfo info{"../evil", "0.0.1", "test plugin: a path-like name"};
#else
  static constexpr PluginInfo info{"bad_declarations", "0.0.1", "test plugin: wrong declarations"};
#endif
  static std::vector<ParamDecl> parameters() {
    std::vector<ParamDecl> p{ParamDecl::number("gain", 1.0).range(0, 2).describe("fine")};
    if (DEFECT(3)) p.push_back(ParamDecl::number("alpha", 5.0).range(0, 1).describe("default out of range"));
    if (DEFECT(4)) p.push_back(ParamDecl::string("mode", "fast", {"dense", "sparse"}).describe("default not a choice"));
    if (DEFECT(5)) {
      ParamDecl d = ParamDecl::integer("n", 3).describe("default of another type");
      d.default_value = std::string("three");
      p.push_back(d);
    }
    if (DEFECT(6)) p.push_back(ParamDecl::number("", 1.0).describe("empty name"));
    if (DEFECT(7)) p.push_back(ParamDecl::number("gain", 1.0).describe("declared twice"));
    if (DEFECT(8)) p.push_back(ParamDecl::number("a.b", 1.0).describe("dotted"));
    if (DEFECT(9)) p.push_back(ParamDecl::string("plugin", "x").describe("reserved"));
    return p;
  }
  static std::vector<std::string> extras() {
    if (DEFECT(10)) return {"y"};                  // one of the trace's own columns
    if (DEFECT(11)) return {"first", "first"};     // each other
    if (DEFECT(12)) return {""};                   // unnamed
    return {};
  }
  explicit BadDeclarations(const BuildContext& ctx) : Predictor(ctx.model->delay, extras()) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    std::fill(yhat.begin(), yhat.end(), y);
    std::fill(extra.begin(), extra.end(), 0.0);
  }
  void do_advance(double) override {}
};
}  // namespace

DELAYLAB_PLUGIN(BadDeclarations)
