// What the predictive laws of Eqs. 31 and 32 share: the design model they
// invert (A, B' with b1 ≠ 0, d), the set point they aim at, y*(t+d+1)
// with look-ahead or y*(t) without, and the output limits [u_min, u_max]
// (the laws' memories keep the applied u, or the applied Δu: their
// anti-windup, as for the controllers of linear_law.hpp).
#pragma once

#include "linear_law.hpp"

#include <delaylab/plugin.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace delaylab::plugins {

inline std::vector<ParamDecl> predictive_law_parameters() {
  std::vector<ParamDecl> p{
      ParamDecl::boolean("lookahead", false).written("look-ahead").describe("use y*(t+d+1) (known ahead) instead of y*(t)")};
  for (auto& decl : output_limit_parameters()) p.push_back(std::move(decl));
  return p;
}

struct PredictiveLaw {
  // `equation` names the law in the error for b1 = 0 ("Eq. 31").
  PredictiveLaw(const BuildContext& ctx, const std::string& equation)
      : a(ctx.model->a),
        b(ctx.model->b_padded()),
        d(ctx.model->delay),
        lookahead(ctx.params.boolean("lookahead")),
        u_min(ctx.params.number("u_min")),
        u_max(ctx.params.number("u_max")) {
    if (b[0] == 0.0) throw ParamError("b", equation + " divides by b1; the design model has b1 = 0");
    if (!(u_min < u_max)) throw ParamError("u_max", "u_max must be greater than u_min");
  }
  bool limited() const { return std::isfinite(u_min) || std::isfinite(u_max); }
  double limit(double u) const { return std::clamp(u, u_min, u_max); }
  // limit() in every lane (<delaylab/lanes.hpp>): std::clamp's u < lo ? lo : hi < u ? hi : u,
  // by selects; without limits std::clamp gives u itself
  LaneDouble limit(LaneDouble u) const {
    if (!limited()) return u;
    using Half = LaneDouble::Half;
    const Half lo{u_min, u_min}, hi{u_max, u_max};
    const auto clamp = [&](Half x) { return LaneDouble::select(x < lo, lo, LaneDouble::select(hi < x, hi, x)); };
    return LaneDouble::halves(clamp(u.lo), clamp(u.hi));
  }
  // y*(t+d+1), or y*(t) without look-ahead.
  double target(std::span<const double> setpoint) const { return setpoint[lookahead ? static_cast<std::size_t>(d) + 1 : 0]; }
  double target(const ControlInput& in) const { return target(in.setpoint); }

  std::vector<double> a, b;  // a1 … an, b1 … bn
  int d;
  bool lookahead;
  double u_min, u_max;
};

}  // namespace delaylab::plugins
