// test_wrong_lanes — a predictor that smooths y, ŷ(t+i|t) = y_f(t) with
// y_f = a·y + (1 − a)·y_f(t−1), whose lanes (<delaylab/lanes.hpp>) compute
// the same filter as y_f + a·(y − y_f): equal in exact arithmetic, not in the
// last bit, so `delaylab check-plugin` must report a FAIL of its "lanes"
// check (and nothing else).
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class WrongLanes final : public Predictor {
 public:
  static constexpr PluginInfo info{"test_wrong_lanes", "0.0.1",
                                   "test plugin: an exponential filter whose lanes reorder its arithmetic"};
  static std::vector<ParamDecl> parameters() { return {ParamDecl::number("a", 0.3).range(0.0, 1.0).describe("the filter's a")}; }
  explicit WrongLanes(const BuildContext& ctx) : Predictor(ctx.model->delay), a_(ctx.params.number("a")) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    y_f_ = a_ * y + (1.0 - a_) * y_f_;
    std::fill(yhat.begin(), yhat.end(), y_f_);
  }
  void do_advance(double) override {}
  bool do_restart(const RandomStream&) override {
    y_f_ = 0.0;
    return true;
  }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return std::make_unique<Lanes>(a_, delay()); }

 private:
  class Lanes final : public PredictorLanes {
   public:
    Lanes(double a, int d) : a_(a), d_(static_cast<std::size_t>(d)) {}
    void restart(std::span<const RandomStream, lane_width>) override { y_f_ = LaneDouble(0.0); }
    void update(const double* y, double* yhat, double*) override {
      y_f_ = y_f_ + a_ * (LaneDouble::load(y) - y_f_);  // the reordering
      for (std::size_t i = 0; i <= d_; ++i) y_f_.store(yhat + i * lane_width);
    }
    void advance(const double*) override {}

   private:
    double a_;
    std::size_t d_;
    LaneDouble y_f_;
  };
  double a_, y_f_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(WrongLanes)
