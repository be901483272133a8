// Parameter declarations and validated parameter values.
//
// A plugin declares each parameter once (name, type, default, range or
// choices, unit, one-line doc). The same declaration drives validation of the
// experiment file, `delaylab describe NAME`, and the resolved parameters
// echoed into every report. A declaration without a default is required.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace delaylab {

enum class ParamType { number, integer, boolean, string, number_list };

std::string_view to_string(ParamType type) noexcept;

using ParamValue = std::variant<double, std::int64_t, bool, std::string, std::vector<double>>;

// A value as TOML would write it: 1.5, 3, true, "text", [1.0, 2.0].
std::string format_value(const ParamValue& value);

struct ParamDecl {
  std::string name;
  ParamType type = ParamType::number;
  std::optional<ParamValue> default_value;  // none: the parameter is required
  // A typical value, where the default alone builds no working plugin (a
  // required parameter, or one whose default means "use another"): what
  // `delaylab check-plugin` builds the plugin with when not told otherwise.
  std::optional<ParamValue> example;
  std::optional<double> min, max;           // inclusive bounds (each element of a list)
  bool min_exclusive = false;               // min is a strict bound
  std::size_t min_items = 0;                // lists: fewest elements
  std::vector<std::string> choices;         // strings: the allowed values, if any
  std::string unit;
  std::string doc;
  std::string symbol;  // as a person writes it in a plot or table: "α", "Rw/Rv", "K_p" (default: the name)

  // Fluent builders: ParamDecl::number("alpha", 1.0).range(0, 1).describe("...").
  static ParamDecl number(std::string name, std::optional<double> def = std::nullopt);
  static ParamDecl integer(std::string name, std::optional<std::int64_t> def = std::nullopt);
  static ParamDecl boolean(std::string name, bool def);
  static ParamDecl string(std::string name, std::optional<std::string> def,
                          std::vector<std::string> choices = {});
  static ParamDecl number_list(std::string name, std::optional<std::vector<double>> def = std::nullopt,
                               std::size_t min_items = 0);
  ParamDecl&& range(double lo, double hi) &&;
  ParamDecl&& at_least(double lo) &&;
  ParamDecl&& above(double lo) &&;  // strictly greater than lo
  ParamDecl&& at_most(double hi) &&;
  ParamDecl&& in_unit(std::string u) &&;
  ParamDecl&& describe(std::string d) &&;
  ParamDecl&& written(std::string symbol) &&;  // ParamDecl::number("alpha", 1.0).written("α")
  ParamDecl&& for_example(ParamValue value) &&;  // ParamDecl::number("tau").for_example(10.0)

  // The symbol, or the name when none is declared.
  const std::string& display() const noexcept { return symbol.empty() ? name : symbol; }

  bool required() const noexcept { return !default_value.has_value(); }
  // "a number in [0, 1]", "one of \"dense\", \"structured\"", ...
  std::string valid_description() const;
  // Empty when `value` satisfies the declaration, else what is wrong.
  std::string check(const ParamValue& value) const;
};

// The validated parameters of one plugin instance: every declared parameter
// has a value (given or default) of its declared type.
class Params {
 public:
  Params() = default;
  explicit Params(std::vector<std::pair<std::string, ParamValue>> values);

  double number(std::string_view name) const;
  std::int64_t integer(std::string_view name) const;
  bool boolean(std::string_view name) const;
  const std::string& string(std::string_view name) const;
  const std::vector<double>& numbers(std::string_view name) const;

  bool has(std::string_view name) const noexcept;
  const ParamValue& value(std::string_view name) const;
  const std::vector<std::pair<std::string, ParamValue>>& entries() const noexcept { return values_; }

 private:
  std::vector<std::pair<std::string, ParamValue>> values_;  // in declaration order
};

}  // namespace delaylab
