#include "grid.hpp"

#include "document.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace delaylab {

namespace {

// One value of an axis: its coordinates and what it changes in a document.
struct Option {
  nlohmann::json coords = nlohmann::json::object();
  std::vector<std::function<void(ExperimentDocument::Impl&, ExperimentDocument&)>> apply;
};
using Axis = std::vector<Option>;

nlohmann::json to_json(const ParamValue& v) {
  return std::visit([](const auto& x) { return nlohmann::json(x); }, v);
}

class Expander {
 public:
  explicit Expander(const ExperimentDocument::Impl& doc) : doc_(doc) {}

  [[noreturn]] void fail(const toml::node* n, const std::string& key, const std::string& msg) const {
    throw ConfigError(origin_of(doc_, "grid." + key, n) + ": grid." + key + ": " + msg);
  }

  // The values of a list / linspace / logspace axis.
  std::vector<ParamValue> values(const toml::node& n, const std::string& key) const {
    std::vector<ParamValue> out;
    if (const toml::array* a = n.as_array()) {
      if (a->empty()) fail(&n, key, "an axis needs at least one value");
      for (const auto& e : *a) {
        auto v = toml_to_value(e);
        if (!v) fail(&e, key, "axis values must be numbers, integers, bools, strings or lists of numbers");
        out.push_back(*v);
      }
      return out;
    }
    if (const toml::table* t = n.as_table()) {
      const bool lin = t->contains("linspace"), log = t->contains("logspace");
      if (t->size() != 1 || !(lin || log))
        fail(&n, key, "expected a list of values, { linspace = [from, to, count] } or { logspace = [from_exp, to_exp, count] }");
      const toml::array* a = (*t)[lin ? "linspace" : "logspace"].as_array();
      if (!a || a->size() != 3 || !(*a)[0].is_number() || !(*a)[1].is_number() || !(*a)[2].is_integer() ||
          (*a)[2].value<std::int64_t>().value_or(0) < 1)
        fail(&n, key, std::string(lin ? "linspace" : "logspace") + " takes [from, to, count] with count an integer ≥ 1");
      const double lo = (*a)[0].value<double>().value_or(0), hi = (*a)[1].value<double>().value_or(0);
      const auto count = static_cast<std::size_t>((*a)[2].value<std::int64_t>().value_or(1));
      for (std::size_t i = 0; i < count; ++i) {
        const double f = count == 1 ? 0.0 : double(i) / double(count - 1);
        const double x = i + 1 == count && count > 1 ? hi : lo + (hi - lo) * f;  // both ends exact
        out.emplace_back(lin ? x : std::pow(10.0, x));
      }
      return out;
    }
    fail(&n, key, "expected a list of values, { linspace = [...] } or { logspace = [...] }");
  }

  Axis path_axis(const std::string& path, const toml::node& n, const std::string& key) const {
    Axis axis;
    const std::string origin = "grid key \"" + key + "\" at " + origin_of(doc_, "grid." + key, &n);
    for (const auto& v : values(n, key)) {
      Option o;
      o.coords[path] = to_json(v);
      o.apply.push_back([path, v, origin](ExperimentDocument::Impl&, ExperimentDocument& d) { d.set_value(path, v, origin); });
      axis.push_back(std::move(o));
    }
    return axis;
  }

  Axis zip_axis(const std::string& name, const toml::table& t) const {
    Axis axis;
    std::size_t len = 0;
    bool first = true;
    for (auto&& [k, v] : t) {
      const std::string key = "zip." + name + "." + std::string(k.str());
      Axis part = path_axis(std::string(k.str()), v, key);
      if (first) {
        axis = std::move(part);
        len = axis.size();
        first = false;
        continue;
      }
      if (part.size() != len)
        fail(&v, key, "zipped axes vary together and need equal lengths: " + std::to_string(part.size()) + " vs " +
                          std::to_string(len));
      for (std::size_t i = 0; i < len; ++i) {
        axis[i].coords.update(part[i].coords);
        for (auto& f : part[i].apply) axis[i].apply.push_back(std::move(f));
      }
    }
    if (axis.empty()) fail(&t, "zip." + name, "a zip group needs at least one axis");
    return axis;
  }

  Axis choice_axis(const std::string& section, const toml::array& entries) const {
    static const std::vector<std::string> sections = {"plant", "predictor", "controller"};
    if (std::find(sections.begin(), sections.end(), section) == sections.end())
      fail(&entries, section, "plugin-choice axes are for plant, predictor or controller");
    Axis axis;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const std::string key = section + "[" + std::to_string(i) + "]";
      const toml::table* entry = entries[i].as_table();
      if (!entry || !entry->contains("plugin"))
        fail(&entries[i], key, "each choice needs plugin = \"...\" (and optional label, parameters, grid)");
      std::string label = (*entry)["label"].value<std::string>().value_or((*entry)["plugin"].value<std::string>().value_or(""));
      toml::table replacement;
      for (auto&& [k, v] : *entry)
        if (k.str() != "label" && k.str() != "grid") replacement.insert(k, v);
      // the choice itself, then its own sub-axes
      Axis sub(1);
      sub[0].coords[section] = label;
      const std::string origin = origin_of(doc_, "grid." + key, entry);
      sub[0].apply.push_back([section, replacement, origin](ExperimentDocument::Impl& impl, ExperimentDocument&) {
        impl.root.insert_or_assign(section, replacement);
        impl.overrides[section] = "grid choice at " + origin;
      });
      if (const toml::node* g = entry->get("grid")) {
        const toml::table* gt = g->as_table();
        if (!gt) fail(g, key + ".grid", "expected a table of sub-axes, e.g. grid = { alpha = [1.0, 0.5] }");
        for (auto&& [k, v] : *gt) {
          const std::string name(k.str());
          const std::string path = name.find('.') == std::string::npos ? section + "." + name : name;
          sub = product(sub, path_axis(path, v, key + ".grid." + name));
        }
      }
      for (auto& o : sub) axis.push_back(std::move(o));
    }
    if (axis.empty()) fail(&entries, section, "a choice axis needs at least one [[grid." + section + "]] entry");
    return axis;
  }

  static Axis product(const Axis& a, const Axis& b) {
    Axis out;
    for (const auto& x : a)
      for (const auto& y : b) {
        Option o = x;
        o.coords.update(y.coords);
        o.apply.insert(o.apply.end(), y.apply.begin(), y.apply.end());
        out.push_back(std::move(o));
      }
    return out;
  }

 private:
  const ExperimentDocument::Impl& doc_;
};


}  // namespace

Grid expand_grid(const ExperimentDocument& document) {
  const ExperimentDocument::Impl& doc = *document.impl_;
  Expander ex(doc);
  Axis cells(1);  // no grid: one cell
  std::vector<std::string> axis_order;  // coordinate names, in the order the file lists their keys
  if (const toml::node* g = doc.root.get("grid")) {
    const toml::table* grid = g->as_table();
    if (!grid) throw ConfigError(origin_of(doc, "grid", g) + ": grid: expected a [grid] table");
    // toml++ tables are sorted by key: restore the file's order (keys made by --set last)
    std::vector<std::pair<std::string, const toml::node*>> entries;
    for (auto&& [k, v] : *grid) entries.emplace_back(std::string(k.str()), &v);
    auto position = [](const toml::node* n) {
      const auto& b = n->source().begin;
      return b.line > 0 ? std::make_pair(b.line, b.column) : std::make_pair(~0u, ~0u);
    };
    std::stable_sort(entries.begin(), entries.end(),
                     [&](const auto& x, const auto& y) { return position(x.second) < position(y.second); });
    std::vector<Axis> paths, zips, choices;
    auto note_axes = [&](const Axis& axis) {
      for (const auto& o : axis)
        for (auto it = o.coords.begin(); it != o.coords.end(); ++it)
          if (std::find(axis_order.begin(), axis_order.end(), it.key()) == axis_order.end())
            axis_order.push_back(it.key());
    };
    for (const auto& [key, node] : entries) {
      const toml::node& v = *node;
      if (key == "zip") {
        const toml::table* zt = v.as_table();
        if (!zt) ex.fail(&v, key, "expected [grid.zip.NAME] tables of axes that vary together");
        for (auto&& [zk, zv] : *zt) {
          if (!zv.is_table()) ex.fail(&zv, "zip." + std::string(zk.str()), "expected a table of axes");
          zips.push_back(ex.zip_axis(std::string(zk.str()), *zv.as_table()));
          note_axes(zips.back());
        }
      } else if (key.find('.') != std::string::npos) {
        paths.push_back(ex.path_axis(key, v, key));
        note_axes(paths.back());
      } else if (const toml::array* arr = v.as_array(); arr && arr->is_array_of_tables() && !arr->empty()) {
        choices.push_back(ex.choice_axis(key, *arr));
        note_axes(choices.back());
      } else {
        ex.fail(&v, key,
                "a grid key is a parameter path (\"predictor.alpha\"), [grid.zip.NAME], or [[grid.<section>]] "
                "plugin choices");
      }
    }
    // choices first (they vary slowest), so that parameter axes apply on top of the chosen plugin
    for (const auto& a : choices) cells = Expander::product(cells, a);
    for (const auto& a : paths) cells = Expander::product(cells, a);
    for (const auto& a : zips) cells = Expander::product(cells, a);
  }
  Grid grid;
  grid.axes = axis_order;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    GridCell c{i, cells[i].coords, document};
    ExperimentDocument::Impl& impl = *c.document.impl_;
    for (const auto& f : cells[i].apply) f(impl, c.document);
    grid.cells.push_back(std::move(c));
  }
  return grid;
}

}  // namespace delaylab
