// What the predictive laws of Eqs. 31 and 32 share: the design model they
// invert (A, B' with b1 ≠ 0, d) and the set point they aim at, y*(t+d+1)
// with look-ahead or y*(t) without.
#pragma once

#include <delaylab/plugin.hpp>

#include <string>
#include <vector>

namespace delaylab::plugins {

inline std::vector<ParamDecl> predictive_law_parameters() {
  return {ParamDecl::boolean("lookahead", false).written("look-ahead").describe("use y*(t+d+1) (known ahead) instead of y*(t)")};
}

struct PredictiveLaw {
  // `equation` names the law in the error for b1 = 0 ("Eq. 31").
  PredictiveLaw(const BuildContext& ctx, const std::string& equation)
      : a(ctx.model->a),
        b(ctx.model->b_padded()),
        d(ctx.model->delay),
        lookahead(ctx.params.boolean("lookahead")) {
    if (b[0] == 0.0) throw ParamError("b", equation + " divides by b1; the design model has b1 = 0");
  }
  // y*(t+d+1), or y*(t) without look-ahead.
  double target(const ControlInput& in) const {
    return in.setpoint[lookahead ? static_cast<std::size_t>(d) + 1 : 0];
  }

  std::vector<double> a, b;  // a1 … an, b1 … bn
  int d;
  bool lookahead;
};

}  // namespace delaylab::plugins
