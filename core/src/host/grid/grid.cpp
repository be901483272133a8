#include "grid.hpp"

#include "document.hpp"
#include "sizes.hpp"


#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <set>

namespace delaylab {

bool same_coordinate(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::fabs(x - y) <= 1e-12 * std::max(std::fabs(x), std::fabs(y));
  }
  return a == b;
}

namespace {
// The document's top-level key a path lies in ("disturbance" for disturbance[0].at).
std::string top_key(const std::string& path) { return path.substr(0, path.find_first_of(".[")); }
}  // namespace

// What one axis value sets in a document: a value at a path, or a section
// replaced by a plugin choice.
struct GridChange {
  std::string section;  // the document's top-level key it changes ("predictor", "disturbance")
  // Whether the change applies depends on this alone, never on the value:
  // the path it sets, or the choice it makes.
  std::string shape;
  std::function<void(ExperimentDocument::Impl&, ExperimentDocument&)> apply;
};

GridCell::GridCell(std::size_t index_, nlohmann::json coords_, ExperimentDocument document)
    : GridCell(index_, std::move(coords_), std::make_shared<const ExperimentDocument>(std::move(document)), {}) {}

GridCell::GridCell(std::size_t index_, nlohmann::json coords_, std::shared_ptr<const ExperimentDocument> base,
                   std::vector<std::shared_ptr<const GridChange>> changes)
    : index(index_), coords(std::move(coords_)), base_(std::move(base)), changes_(std::move(changes)) {}

ExperimentDocument GridCell::document() const {
  static const std::set<std::string> grid_tables = {"grid", "plot", "expect", "tune"};  // tune: `delaylab tune`
  const ExperimentDocument::Impl& from = *base_->impl_;
  auto impl = std::make_unique<ExperimentDocument::Impl>();
  for (auto&& [k, v] : from.root)
    if (!grid_tables.count(std::string(k.str()))) impl->root.insert(k, v);
  impl->file = from.file;
  impl->display = from.display;
  impl->text = from.text;
  impl->overrides = from.overrides;
  impl->original = from.original;
  ExperimentDocument doc(std::move(impl));
  for (const auto& c : changes_) c->apply(*doc.impl_, doc);
  return doc;
}

std::optional<std::int64_t> GridCell::integer_at(const std::string& path) const {
  const std::string section = top_key(path);
  for (const auto& c : changes_)
    if (c->section == section) return document().integer_at(path);
  return base_->integer_at(path);
}

namespace {

// One value of an axis: its coordinates and what it changes in a document.
struct Option {
  nlohmann::json coords = nlohmann::json::object();
  std::vector<std::shared_ptr<const GridChange>> apply;
};
using Axis = std::vector<Option>;

bool has_nan(const ParamValue& v) {
  if (const double* x = std::get_if<double>(&v)) return std::isnan(*x);
  if (const auto* l = std::get_if<std::vector<double>>(&v))
    return std::any_of(l->begin(), l->end(), [](double x) { return std::isnan(x); });
  return false;
}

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
        if (has_nan(*v)) fail(&e, key, "nan is no value of any parameter");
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
          (*a)[2].value_exact<std::int64_t>().value_or(0) < 1)
        fail(&n, key, std::string(lin ? "linspace" : "logspace") + " takes [from, to, count] with count an integer ≥ 1");
      const double lo = (*a)[0].value<double>().value_or(0), hi = (*a)[1].value<double>().value_or(0);
      if (!std::isfinite(lo) || !std::isfinite(hi))
        fail(&n, key, std::string(lin ? "linspace" : "logspace") + " needs finite ends, got [" +
                          format_value(lo) + ", " + format_value(hi) + "]");
      // count_cells() has bounded the product of every axis's count before this allocates
      const auto count = static_cast<std::size_t>((*a)[2].value_exact<std::int64_t>().value_or(1));
      for (std::size_t i = 0; i < count; ++i) {
        const double f = count == 1 ? 0.0 : double(i) / double(count - 1);
        const double x = i + 1 == count && count > 1 ? hi : lo + (hi - lo) * f;  // both ends exact
        const double v = lin ? x : std::pow(10.0, x);
        if (!std::isfinite(v))
          fail(&n, key, "10^" + std::to_string(x) + " overflows a double: logspace exponents must be at most 308");
        out.emplace_back(v);
      }
      return out;
    }
    fail(&n, key, "expected a list of values, { linspace = [...] } or { logspace = [...] }");
  }

  // `alone`: not part of a zip, whose tuples, not values, must differ.
  Axis path_axis(const std::string& path, const toml::node& n, const std::string& key, bool alone = true) const {
    static const std::set<std::string> per_experiment = {"experiment.replicates", "experiment.name"};
    if (per_experiment.count(path))
      fail(&n, key, "'" + path + "' is one for the whole grid (every cell runs the same replicates into one "
                    "folder): set it in [experiment], not as an axis");
    Axis axis;
    const std::string origin = "grid key \"" + key + "\" at " + origin_of(doc_, "grid." + key, &n);
    for (const auto& v : values(n, key)) {
      Option o;
      o.coords[path] = to_json(v);
      o.apply.push_back(std::make_shared<const GridChange>(GridChange{
          top_key(path), "set " + path,
          [path, v, origin](ExperimentDocument::Impl&, ExperimentDocument& d) { d.set_value(path, v, origin); }}));
      axis.push_back(std::move(o));
    }
    if (alone) refuse_repeats(axis, &n, key);
    return axis;
  }

  // Two values of one axis that select_cells() cannot tell apart would make
  // cells that no output, plot or claim can tell apart.
  void refuse_repeats(const Axis& axis, const toml::node* n, const std::string& key) const {
    auto before = [](const nlohmann::json& a, const nlohmann::json& b) {  // numbers by value, then the rest
      for (auto it = a.begin(); it != a.end(); ++it) {
        const auto& x = it.value();
        const auto& y = b.at(it.key());
        if (x.is_number() && y.is_number()) {
          if (x.get<double>() != y.get<double>()) return x.get<double>() < y.get<double>();
        } else if (x != y) {
          return x.is_number() || (!y.is_number() && x.dump() < y.dump());
        }
      }
      return false;
    };
    std::vector<const nlohmann::json*> sorted;
    for (const auto& o : axis) sorted.push_back(&o.coords);
    std::sort(sorted.begin(), sorted.end(), [&](const auto* a, const auto* b) { return before(*a, *b); });
    for (std::size_t i = 0; i + 1 < sorted.size(); ++i) {
      const auto& a = *sorted[i];
      const auto& b = *sorted[i + 1];
      bool same = true;
      for (auto it = a.begin(); it != a.end() && same; ++it) same = same_coordinate(it.value(), b.at(it.key()));
      if (same) fail(n, key, "the value " + a.dump() + " comes twice (or two values equal to 1e-12): each cell must "
                             "have coordinates of its own");
    }
  }

  Axis zip_axis(const std::string& name, const toml::table& t) const {
    Axis axis;
    std::size_t len = 0;
    bool first = true;
    for (auto&& [k, v] : t) {
      const std::string key = "zip." + name + "." + std::string(k.str());
      Axis part = path_axis(std::string(k.str()), v, key, false);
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
    refuse_repeats(axis, &t, "zip." + name);
    return axis;
  }

  Axis choice_axis(const std::string& section, const toml::array& entries) const {
    if (!is_choice_section(section)) fail(&entries, section, "plugin-choice axes are for plant, predictor or controller");
    Axis axis;
    std::map<std::string, std::string> labelled;  // label → where its choice is
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const std::string key = section + "[" + std::to_string(i) + "]";
      const toml::table* entry = entries[i].as_table();
      if (!entry || !entry->contains("plugin"))
        fail(&entries[i], key, "each choice needs plugin = \"...\" (and optional label, parameters, grid)");
      if (!(*entry)["plugin"].is_string()) fail(entry->get("plugin"), key + ".plugin", "expected a plugin name (a string)");
      if (entry->contains("label") && !(*entry)["label"].is_string())
        fail(entry->get("label"), key + ".label", "expected a string");
      std::string label = (*entry)["label"].value<std::string>().value_or((*entry)["plugin"].value<std::string>().value_or(""));
      const std::string here = origin_of(doc_, "grid." + key, entry);
      if (const auto [it, fresh] = labelled.emplace(label, here); !fresh)
        fail(entry, key + ".label", "a second choice labelled \"" + label + "\" (the first is at " + it->second +
                                         "): each choice needs a label of its own (label = \"...\")");
      toml::table replacement;
      for (auto&& [k, v] : *entry)
        if (k.str() != "label" && k.str() != "grid" && k.str() != "with") replacement.insert(k, v);
      const auto companions = companion_sections(*entry, section, key);
      // the choice itself, then its own sub-axes
      Axis sub(1);
      sub[0].coords[section] = label;
      const std::string origin = origin_of(doc_, "grid." + key, entry);
      // a key a --set gave this choice (grid.predictor[KFP].alpha=…) is named by that --set in errors
      std::map<std::string, std::string> set_here;
      for (auto&& [k, v] : replacement)
        if (const auto it = doc_.overrides.find("grid." + key + "." + std::string(k.str())); it != doc_.overrides.end())
          set_here[section + "." + std::string(k.str())] = it->second;
      sub[0].apply.push_back(std::make_shared<const GridChange>(GridChange{
          section, "choose " + key,
          [section, replacement, origin, set_here](ExperimentDocument::Impl& impl, ExperimentDocument&) {
            impl.root.insert_or_assign(section, replacement);
            impl.overrides[section] = "grid choice at " + origin;
            for (const auto& [path, from] : set_here) impl.overrides[path] = from;
          }}));
      for (const auto& companion : companions) {
        // not a structured binding: the lambda below captures both, which clang 14 refuses of a binding
        const auto& other = companion.first;
        const auto& table = companion.second;
        std::map<std::string, std::string> other_set_here;  // grid.controller[SP].with.predictor.alpha=… by --set
        for (auto&& [k, v] : table)
          if (const auto it = doc_.overrides.find("grid." + key + ".with." + other + "." + std::string(k.str()));
              it != doc_.overrides.end())
            other_set_here[other + "." + std::string(k.str())] = it->second;
        sub[0].apply.push_back(std::make_shared<const GridChange>(GridChange{
            other, "choose " + key + " with " + other,
            [other, table, origin, other_set_here](ExperimentDocument::Impl& impl, ExperimentDocument&) {
              impl.root.insert_or_assign(other, table);
              impl.overrides[other] = "grid choice at " + origin;
              for (const auto& [path, from] : other_set_here) impl.overrides[path] = from;
            }}));
      }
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

  // The sections a choice sets besides its own, from its `with` table: a
  // scheme that is a (predictor, controller) pair is one choice,
  //   [[grid.controller]]  label = "SP+PI"  plugin = "pid" …  with = { predictor = { plugin = "smith" } }
  // so that a study's cells are the schemes it compares, not every pairing.
  std::vector<std::pair<std::string, toml::table>> companion_sections(const toml::table& entry, const std::string& section,
                                                                      const std::string& key) const {
    std::vector<std::pair<std::string, toml::table>> out;
    const toml::node* w = entry.get("with");
    if (!w) return out;
    const toml::table* wt = w->as_table();
    if (!wt)
      fail(w, key + ".with", "expected a table of the sections this choice sets too, e.g. with = { predictor = "
                             "{ plugin = \"smith\" } }");
    for (auto&& [k, v] : *wt) {
      const std::string other(k.str());
      const std::string here = key + ".with." + other;
      if (other == section || !is_choice_section(other))
        fail(&v, here, "a choice sets with it another of plant, predictor, controller (its own section [" + section +
                           "] is the choice itself), not '" + other + "'");
      const toml::table* t = v.as_table();
      if (!t || !t->contains("plugin") || !(*t)["plugin"].is_string())
        fail(&v, here, "expected the section as a table with its plugin, e.g. " + other +
                           " = { plugin = \"...\", <its parameters> }");
      out.emplace_back(other, *t);
    }
    return out;
  }

  static bool is_choice_section(const std::string& section) {
    static const std::vector<std::string> sections = {"plant", "predictor", "controller"};
    return std::find(sections.begin(), sections.end(), section) != sections.end();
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

namespace {

static_assert(sizeof(std::size_t) == sizeof(std::uint64_t), "sizes are counted in 64 bits");

// The number of values of a list / linspace / logspace axis; 1 when malformed.
std::optional<std::uint64_t> count_values(const toml::node& n) {
  if (const toml::array* a = n.as_array()) return std::max<std::uint64_t>(a->size(), 1);
  if (const toml::table* t = n.as_table(); t && t->size() == 1) {
    const toml::array* a = (*t)[t->contains("linspace") ? "linspace" : "logspace"].as_array();
    if (a && a->size() == 3 && (*a)[2].is_integer()) {
      const std::int64_t c = (*a)[2].value_exact<std::int64_t>().value_or(1);
      return c > 1 ? static_cast<std::uint64_t>(c) : 1;
    }
  }
  return 1;
}

}  // namespace

std::optional<std::size_t> count_cells(const ExperimentDocument& document) {
  const toml::node* g = document.impl_->root.get("grid");
  const toml::table* grid = g ? g->as_table() : nullptr;
  std::optional<std::uint64_t> cells = 1;
  if (!grid) return cells;
  for (auto&& [k, v] : *grid) {
    if (k.str() == "zip") {  // a zip group is as long as its axes (the longest, until their lengths are checked)
      if (const toml::table* zt = v.as_table())
        for (auto&& [zk, zv] : *zt)
          if (const toml::table* axes = zv.as_table()) {
            std::optional<std::uint64_t> longest = 1;
            for (auto&& [ak, av] : *axes) {
              const auto n = count_values(av);
              longest = n && longest ? std::max(*n, *longest) : std::optional<std::size_t>();
            }
            cells = checked_mul(cells, longest);
          }
    } else if (const toml::array* arr = v.as_array(); arr && arr->is_array_of_tables() && !arr->empty()) {
      std::optional<std::uint64_t> choices = 0;  // the sum over choices of their sub-grids' sizes
      for (const auto& entry : *arr) {
        std::optional<std::uint64_t> sub = 1;
        if (const toml::table* sg = (*entry.as_table())["grid"].as_table())
          for (auto&& [sk, sv] : *sg) sub = checked_mul(sub, count_values(sv));
        choices = checked_add(choices, sub);
      }
      cells = checked_mul(cells, choices);
    } else {
      cells = checked_mul(cells, count_values(v));
    }
    if (!cells) return cells;
  }
  return cells;
}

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
    std::map<std::string, std::string> axis_of;  // coordinate → the grid key whose axis sets it
    auto note_axes = [&](const Axis& axis, const std::string& key, const toml::node& n) {
      std::set<std::string> names;
      for (const auto& o : axis)
        for (auto it = o.coords.begin(); it != o.coords.end(); ++it) names.insert(it.key());
      for (const auto& name : names) {
        if (const auto [it, fresh] = axis_of.emplace(name, key); !fresh)
          ex.fail(&n, key, "'" + name + "' is an axis of grid key \"" + it->second +
                               "\" too: one coordinate, one axis (zip them to vary them together)");
      }
      for (const auto& o : axis)  // in the order the file writes them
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
          note_axes(zips.back(), "zip." + std::string(zk.str()), zv);
        }
      } else if (key.find('.') != std::string::npos) {
        paths.push_back(ex.path_axis(key, v, key));
        note_axes(paths.back(), key, v);
      } else if (const toml::array* arr = v.as_array(); arr && arr->is_array_of_tables() && !arr->empty()) {
        choices.push_back(ex.choice_axis(key, *arr));
        note_axes(choices.back(), key, v);
      } else {
        ex.fail(&v, key,
                "a grid key is a parameter path (\"predictor.alpha\"), [grid.zip.NAME], or [[grid.<section>]] "
                "plugin choices");
      }
    }
    // A section that one axis's choices set `with` them and another axis
    // varies would be set twice, and a cell's coordinates would lie about it.
    for (const auto& [key, node] : entries) {
      const toml::array* arr = node->as_array();
      if (!arr || !arr->is_array_of_tables()) continue;
      for (std::size_t i = 0; i < arr->size(); ++i)
        if (const toml::table* with = (*(*arr)[i].as_table())["with"].as_table())
          for (auto&& [k, v] : *with)
            if (const toml::node* other = grid->get(k.str()); other && other->is_array_of_tables())
              ex.fail(&v, key + "[" + std::to_string(i) + "].with." + std::string(k.str()),
                      "[" + std::string(k.str()) + "] is varied by the axis [[grid." + std::string(k.str()) +
                          "]] already; a choice cannot set it too (make the schemes one axis: give each [[grid." +
                          key + "]] entry its own with = { " + std::string(k.str()) + " = { … } })");
    }
    // choices first (they vary slowest), so that parameter axes apply on top of the chosen plugin
    for (const auto& a : choices) cells = Expander::product(cells, a);
    for (const auto& a : paths) cells = Expander::product(cells, a);
    for (const auto& a : zips) cells = Expander::product(cells, a);
  }
  Grid grid;
  grid.axes = axis_order;
  const auto base = std::make_shared<const ExperimentDocument>(document);
  grid.cells.reserve(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i)
    grid.cells.push_back(GridCell(i, std::move(cells[i].coords), base, std::move(cells[i].apply)));
  // Whether a cell's changes apply depends on their shapes alone (the
  // paths they set and the choices they make), so the first cell of each
  // shape stands for every cell of it: the error reported is the first
  // failing cell's, as if every cell's document had been made.
  std::map<std::string, std::size_t> first_of_shape;
  for (std::size_t i = 0; i < grid.cells.size(); ++i) {
    std::string shape;
    for (const auto& c : grid.cells[i].changes_) shape += c->shape + '\n';
    first_of_shape.emplace(std::move(shape), i);
  }
  std::vector<std::size_t> firsts;
  for (const auto& [shape, i] : first_of_shape) firsts.push_back(i);
  std::sort(firsts.begin(), firsts.end());
  for (const std::size_t i : firsts) (void)grid.cells[i].document();
  return grid;
}

}  // namespace delaylab
