// test_many_states — a disturbance ξ(t) = 0 that claims a linear realization
// of `states` states (A = 0.5·I, ξ = the mean of the states, all at rest).
// For the bound on the exact analysis: a loop of thousands of states must be
// refused before the analysis allocates for it (at 3000 states it took 22 s
// and 0.67 GB), and `validate` must answer at once.
#include <delaylab/plugin.hpp>

#include <algorithm>

namespace {
using namespace delaylab;

class ManyStates final : public Disturbance {
 public:
  static constexpr PluginInfo info{"test_many_states", "0.0.1", "test plugin: a linear realization of many states"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::integer("states", 3000).range(1, 20000).describe("states of the claimed realization")};
  }
  explicit ManyStates(const BuildContext& ctx) : states_(static_cast<Eigen::Index>(ctx.params.integer("states"))) {}

 protected:
  void do_values(long, std::span<double> out) override { std::fill(out.begin(), out.end(), 0.0); }
  bool do_restart(const RandomStream&) override { return true; }
  Linearity do_linearity() const override {
    LinearRealization r;
    r.A = 0.5 * Eigen::MatrixXd::Identity(states_, states_);
    r.B = Eigen::MatrixXd::Zero(states_, 0);
    r.C = Eigen::MatrixXd::Constant(1, states_, 1.0 / double(states_));
    r.D = Eigen::MatrixXd::Zero(1, 0);
    return Linearity::of(std::move(r));
  }

 private:
  Eigen::Index states_;
};
}  // namespace

DELAYLAB_PLUGIN(ManyStates)
