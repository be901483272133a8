// How plots and tables write what a grid varies and what a trace records,
// from the declarations, so that a figure reads without the experiment file:
// a parameter path by the symbol its plugin declares (ParamDecl::written),
// a coordinate as "Rw/Rv = 0.01", a signal as a quantity ("ŷ(t+d|t)").
#pragma once

#include "config.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace delaylab {

// The declaration behind a parameter path ("predictor.rw_over_rv",
// "disturbance[0].size", "model.gain_factor") in experiment `e`, or null
// (a plugin-choice axis, an unknown path).
const ParamDecl* declaration_of(const Experiment& e, const std::string& path);

// An axis as a person writes it: "Rw/Rv", "T_i [samples]" (with_unit), "α";
// a choice axis, or a path without a declaration, as it is named.
std::string axis_label(const Experiment& e, const std::string& axis, bool with_unit = false);

// A coordinate's value: a number by format_number ("0.01", "1e-5"), a
// choice's label as it is, a list as [a, b].
std::string coordinate_text(const nlohmann::json& value);

// One coordinate of a cell: "Rw/Rv = 0.01", "T_i = 14.2 samples"; a
// choice axis by its label alone ("KFP").
std::string coordinate_label(const Experiment& e, const std::string& axis, const nlohmann::json& value);

// A trace column as a quantity: y(t), y(t) noise-free, y*(t), u(t), ξ(t),
// ŷ(t+d|t), and a predictor's extra signals by the labels it declares
// (Predictor::extra_labels); an unknown name as it is.
std::string signal_label(const Experiment& e, const std::string& signal);

// A metric as a quantity, for axis labels: var_e → "var(y − y*)",
// exact_var_e → "var(y − y*), exact stationary"; an unknown name as it is.
std::string metric_label(const std::string& metric);

}  // namespace delaylab
