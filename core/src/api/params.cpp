#include <delaylab/errors.hpp>
#include <delaylab/params.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace delaylab {

std::string_view to_string(ParamType type) noexcept {
  switch (type) {
    case ParamType::number: return "number";
    case ParamType::integer: return "integer";
    case ParamType::boolean: return "bool";
    case ParamType::string: return "string";
    case ParamType::number_list: return "list of numbers";
  }
  return "?";
}

namespace {
std::string format_number(double v) {
  // the shortest digits that read back exactly, written as a person writes
  // them: "10", "0.0001", "123456.5"; scientific only for very small or very
  // large magnitudes ("1e-05", "1e+20"), never "1e+01"
  const double magnitude = std::fabs(v);
  const auto format = magnitude == 0.0 || (magnitude >= 1e-4 && magnitude < 1e16) ? std::chars_format::fixed
                                                                                 : std::chars_format::scientific;
  char buf[400];
  const auto end = std::to_chars(buf, buf + sizeof buf, v, format).ptr;
  std::string s(buf, end);
  if (std::isfinite(v) && s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}
}  // namespace

std::string format_value(const ParamValue& value) {
  struct Visitor {
    std::string operator()(double v) const { return format_number(v); }
    std::string operator()(std::int64_t v) const { return std::to_string(v); }
    std::string operator()(bool v) const { return v ? "true" : "false"; }
    std::string operator()(const std::string& v) const { return "\"" + v + "\""; }
    std::string operator()(const std::vector<double>& v) const {
      std::string s = "[";
      for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + format_number(v[i]);
      return s + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

ParamDecl ParamDecl::number(std::string name, std::optional<double> def) {
  ParamDecl p;
  p.name = std::move(name);
  p.type = ParamType::number;
  if (def) p.default_value = *def;
  return p;
}
ParamDecl ParamDecl::integer(std::string name, std::optional<std::int64_t> def) {
  ParamDecl p;
  p.name = std::move(name);
  p.type = ParamType::integer;
  if (def) p.default_value = *def;
  return p;
}
ParamDecl ParamDecl::boolean(std::string name, bool def) {
  ParamDecl p;
  p.name = std::move(name);
  p.type = ParamType::boolean;
  p.default_value = def;
  return p;
}
ParamDecl ParamDecl::string(std::string name, std::optional<std::string> def, std::vector<std::string> choices) {
  ParamDecl p;
  p.name = std::move(name);
  p.type = ParamType::string;
  if (def) p.default_value = *def;
  p.choices = std::move(choices);
  return p;
}
ParamDecl ParamDecl::number_list(std::string name, std::optional<std::vector<double>> def, std::size_t min_items) {
  ParamDecl p;
  p.name = std::move(name);
  p.type = ParamType::number_list;
  if (def) p.default_value = *def;
  p.min_items = min_items;
  return p;
}
ParamDecl&& ParamDecl::range(double lo, double hi) && {
  min = lo;
  max = hi;
  return std::move(*this);
}
ParamDecl&& ParamDecl::at_least(double lo) && {
  min = lo;
  return std::move(*this);
}
ParamDecl&& ParamDecl::above(double lo) && {
  min = lo;
  min_exclusive = true;
  return std::move(*this);
}
ParamDecl&& ParamDecl::at_most(double hi) && {
  max = hi;
  return std::move(*this);
}
ParamDecl&& ParamDecl::in_unit(std::string u) && {
  unit = std::move(u);
  return std::move(*this);
}
ParamDecl&& ParamDecl::describe(std::string d) && {
  doc = std::move(d);
  return std::move(*this);
}
ParamDecl&& ParamDecl::written(std::string s) && {
  symbol = std::move(s);
  return std::move(*this);
}

ParamDecl&& ParamDecl::for_example(ParamValue value) && {
  example = std::move(value);
  return std::move(*this);
}

namespace {
// The declaration's default when it is an infinite number, else 0.
double infinite_default(const ParamDecl& d) {
  const double* v = d.default_value ? std::get_if<double>(&*d.default_value) : nullptr;
  return v && std::isinf(*v) ? *v : 0.0;
}
}  // namespace

std::string ParamDecl::valid_description() const {
  std::string what;
  switch (type) {
    case ParamType::number:
      what = min && max ? "a number" : "a finite number";  // a range of two bounds says it
      if (const double inf = infinite_default(*this); inf != 0) what += inf > 0 ? " or inf" : " or -inf";
      break;
    case ParamType::integer: what = "an integer"; break;
    case ParamType::boolean: what = "true or false"; break;
    case ParamType::string: what = "a string"; break;
    case ParamType::number_list:
      what = "a list of numbers";
      if (min_items > 0) what += " (at least " + std::to_string(min_items) + ")";
      break;
  }
  if (!choices.empty()) {
    what = "one of ";
    for (std::size_t i = 0; i < choices.size(); ++i) what += (i ? ", \"" : "\"") + choices[i] + "\"";
  }
  if (min || max) {
    auto bound = [&](double v) {
      return type == ParamType::integer ? std::to_string(static_cast<long long>(v)) : format_number(v);
    };
    const std::string lo = min ? bound(*min) : "-inf";
    const std::string hi = max ? bound(*max) : "inf";
    if (type == ParamType::number_list) what += ", each";
    if (min && max)
      what += std::string(" in ") + (min_exclusive ? "(" : "[") + lo + ", " + hi + "]";
    else if (min)
      what += (min_exclusive ? " > " : " ≥ ") + lo;
    else
      what += " ≤ " + hi;
  }
  return what;
}

namespace {
bool in_range(const ParamDecl& d, double v) {
  if (std::isnan(v)) return false;
  if (d.min && (d.min_exclusive ? !(v > *d.min) : !(v >= *d.min))) return false;
  if (d.max && !(v <= *d.max)) return false;
  return true;
}
}  // namespace

std::string ParamDecl::check(const ParamValue& value) const {
  // built only for a value that fails: check() runs for every parameter of every cell of a grid
  const auto want = [this] { return "expected " + valid_description(); };
  switch (type) {
    case ParamType::number: {
      const double* v = std::get_if<double>(&value);
      if (!v) return want();
      // Infinity means something only where the default says so (u_max = inf: no limit); kp = inf or
      // an infinite variance would be taken at its word and fail, or look finite, later.
      if (std::isinf(*v) && *v != infinite_default(*this)) return format_value(value) + " is not finite: " + want();
      if (!in_range(*this, *v)) return format_value(value) + " is out of range: " + want();
      return {};
    }
    case ParamType::integer: {
      const std::int64_t* v = std::get_if<std::int64_t>(&value);
      if (!v) return want();
      if (!in_range(*this, static_cast<double>(*v))) return format_value(value) + " is out of range: " + want();
      return {};
    }
    case ParamType::boolean:
      return std::holds_alternative<bool>(value) ? std::string{} : want();
    case ParamType::string: {
      const std::string* v = std::get_if<std::string>(&value);
      if (!v) return want();
      if (!choices.empty() && std::find(choices.begin(), choices.end(), *v) == choices.end())
        return format_value(value) + " is not allowed: " + want();
      return {};
    }
    case ParamType::number_list: {
      const auto* v = std::get_if<std::vector<double>>(&value);
      if (!v) return want();
      if (v->size() < min_items) return format_value(value) + " has too few elements: " + want();
      for (double x : *v) {
        if (!std::isfinite(x)) return format_value(value) + " has an element that is not finite: " + want();
        if (!in_range(*this, x)) return format_value(value) + " has an element out of range: " + want();
      }
      return {};
    }
  }
  return want();
}

Params::Params(std::vector<std::pair<std::string, ParamValue>> values) : values_(std::move(values)) {}

bool Params::has(std::string_view name) const noexcept {
  return std::any_of(values_.begin(), values_.end(), [&](const auto& e) { return e.first == name; });
}

const ParamValue& Params::value(std::string_view name) const {
  for (const auto& e : values_)
    if (e.first == name) return e.second;
  throw ParamError(std::string(name), "parameter '" + std::string(name) + "' was read but is not declared");
}

namespace {
template <class T>
const T& get_as(const Params& p, std::string_view name, const char* type) {
  const T* v = std::get_if<T>(&p.value(name));
  if (!v) throw ParamError(std::string(name), "parameter '" + std::string(name) + "' is not " + type);
  return *v;
}
}  // namespace

double Params::number(std::string_view name) const { return get_as<double>(*this, name, "a number"); }
std::int64_t Params::integer(std::string_view name) const {
  return get_as<std::int64_t>(*this, name, "an integer");
}
bool Params::boolean(std::string_view name) const { return get_as<bool>(*this, name, "a bool"); }
const std::string& Params::string(std::string_view name) const {
  return get_as<std::string>(*this, name, "a string");
}
const std::vector<double>& Params::numbers(std::string_view name) const {
  return get_as<std::vector<double>>(*this, name, "a list of numbers");
}

}  // namespace delaylab
