#include "config.hpp"
#include "utf8.hpp"

#include "document.hpp"
#include "output_name.hpp"
#include "seconds.hpp"
#include "sizes.hpp"

#include <delaylab/continuous.hpp>

#include <nlohmann/json.hpp>

#include <delaylab/limits.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <set>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

namespace delaylab {

namespace fs = std::filesystem;

std::string who(const PluginSpec& spec) { return std::string(to_string(spec.entry->kind)) + " '" + spec.entry->name + "'"; }

const SourceLocation& PluginSpec::where(const std::string& key) const {
  const auto it = key_at.find(key);
  return it == key_at.end() ? at : it->second;
}

std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  // Edit distance counting a swap of two neighbours as one edit (optimal
  // string alignment): `pdi` is one edit from `pid`, two from `ipdt`.
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    std::vector<std::size_t> before(c.size() + 1), prev(c.size() + 1), row(c.size() + 1);
    for (std::size_t j = 0; j <= c.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= word.size(); ++i) {
      before.swap(prev);
      prev.swap(row);
      row[0] = i;
      for (std::size_t j = 1; j <= c.size(); ++j) {
        row[j] = std::min({prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (word[i - 1] == c[j - 1] ? 0u : 1u)});
        if (i > 1 && j > 1 && word[i - 1] == c[j - 2] && word[i - 2] == c[j - 1])
          row[j] = std::min(row[j], before[j - 2] + 1);
      }
    }
    if (row[c.size()] < best_d) {
      best_d = row[c.size()];
      best = c;
    }
  }
  return best;
}


ExperimentDocument::ExperimentDocument(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ExperimentDocument::ExperimentDocument(const ExperimentDocument& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
ExperimentDocument& ExperimentDocument::operator=(const ExperimentDocument& o) {
  impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}
ExperimentDocument::ExperimentDocument(ExperimentDocument&&) noexcept = default;
ExperimentDocument& ExperimentDocument::operator=(ExperimentDocument&&) noexcept = default;
ExperimentDocument::~ExperimentDocument() = default;

const fs::path& ExperimentDocument::file() const noexcept { return impl_->file; }
std::string ExperimentDocument::source_text() const { return *impl_->text; }
std::optional<std::int64_t> whole_number(const toml::node* node) {
  if (!node) return std::nullopt;
  if (const auto i = node->value_exact<std::int64_t>()) return i;
  // a whole number written as 3.0 is an integer, as params() reads it; never
  // toml++'s value<int64_t>() on a float, which converts 1e300 with undefined
  // behaviour
  const auto x = node->value_exact<double>();
  if (x && *x == std::floor(*x) && std::fabs(*x) < 9e15) return static_cast<std::int64_t>(*x);
  return std::nullopt;
}

std::optional<std::int64_t> ExperimentDocument::integer_at(const std::string& path) const {
  return whole_number(impl_->root.at_path(path).node());
}

namespace {

std::string where_text(const std::string& display, const toml::source_region& r) {
  return display + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column);
}

ExperimentDocument::Impl parse_impl(const std::string& text, const std::string& display, const fs::path& file) {
  ExperimentDocument::Impl impl;
  impl.file = file;
  impl.display = display;
  impl.text = std::make_shared<const std::string>(text);
  try {
    impl.root = toml::parse(text, display);
    impl.original = std::make_shared<const toml::table>(toml::parse(text, display));
  } catch (const toml::parse_error& e) {
    throw ConfigError(where_text(display, e.source()) + ": TOML syntax error: " + std::string(e.description()));
  }
  return impl;
}

}  // namespace

namespace {

// The file's text, refused at once unless it is a regular file of text of
// at most max_experiment_file_bytes: opened without blocking (a FIFO has no
// writer to wait for) and checked on the open descriptor, read no further
// than the limit (/dev/zero, a 100 MB file), and free of NUL bytes (a binary).
std::string read_experiment_file(const fs::path& file) {
  const std::string name = file.string();
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw ConfigError(name + ": cannot read the experiment file: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw ConfigError(name + ": cannot read the experiment file: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw ConfigError(name + ": not a regular file (" +
                      std::string(S_ISDIR(st.st_mode) ? "a folder" : S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISCHR(st.st_mode) ? "a device" : "not a file of text") +
                      "); an experiment file is a TOML text file");
  const auto limit = static_cast<std::size_t>(max_experiment_file_bytes);
  if (static_cast<std::uint64_t>(st.st_size) > max_experiment_file_bytes)
    throw ConfigError(name + ": " + format_bytes(static_cast<std::uint64_t>(st.st_size)) +
                      ", more than an experiment file may be (" + format_bytes(max_experiment_file_bytes) + ")");
  std::string text(limit + 1, '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw ConfigError(name + ": cannot read the experiment file: " + std::strerror(errno));
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got > limit)  // it grew while we read it
    throw ConfigError(name + ": more than an experiment file may be (" + format_bytes(max_experiment_file_bytes) + ")");
  text.resize(got);
  if (const auto nul = text.find('\0'); nul != std::string::npos)
    throw ConfigError(name + ": not a text file (a NUL byte at offset " + std::to_string(nul) +
                      "); an experiment file is a TOML text file");
  return text;
}

}  // namespace

ExperimentDocument ExperimentDocument::parse_file(const fs::path& file) {
  return ExperimentDocument(std::make_unique<Impl>(parse_impl(read_experiment_file(file), file.string(), file)));
}

ExperimentDocument ExperimentDocument::parse_string(const std::string& text, const std::string& name) {
  return ExperimentDocument(std::make_unique<Impl>(parse_impl(text, name, {})));
}

ExperimentDocument ExperimentDocument::parse_text(const std::string& text, const fs::path& file) {
  return ExperimentDocument(std::make_unique<Impl>(parse_impl(text, file.string(), file)));
}

namespace {

// One step of a parameter path: a key, optionally indexed (disturbance[0])
// or, in an array of labelled tables, selected by label (grid.predictor[KFP]).
struct PathStep {
  std::string key;
  std::optional<std::size_t> index;
  std::string label;  // [LABEL] that is not a number; parent_table() turns it into the index
};

// "section.key", "disturbance[0].at", "grid.predictor[KFP].alpha"; a key in
// double quotes may hold dots, as TOML's quoted keys do: grid."model.gain_factor".
std::vector<PathStep> split_path(const std::string& path, const std::string& origin, std::size_t min_steps = 2) {
  std::vector<PathStep> steps;
  std::size_t i = 0;
  while (true) {
    PathStep s;
    if (i < path.size() && path[i] == '"') {
      const auto close = path.find('"', i + 1);
      if (close == std::string::npos)
        throw ConfigError(origin + ": bad parameter path '" + path + "': a quote opened at character " +
                          std::to_string(i + 1) + " is not closed (e.g. grid.\"model.gain_factor\")");
      s.key = path.substr(i + 1, close - i - 1);
      i = close + 1;
      if (s.key.empty()) throw ConfigError(origin + ": bad parameter path '" + path + "': empty name");
    } else {
      const auto end = path.find_first_of(".[\"", i);
      s.key = path.substr(i, end == std::string::npos ? std::string::npos : end - i);
      i = end == std::string::npos ? path.size() : end;
      if (s.key.empty()) throw ConfigError(origin + ": bad parameter path '" + path + "': empty name");
      if (i < path.size() && path[i] == '"')
        throw ConfigError(origin + ": bad parameter path '" + path + "': a quote inside a name; quote a whole key, "
                          "e.g. grid.\"model.gain_factor\"");
    }
    if (i < path.size() && path[i] == '[') {
      const auto rb = path.find(']', i);
      if (rb == std::string::npos)
        throw ConfigError(origin + ": bad parameter path '" + path + "': expected name[index] or name[LABEL]");
      const std::string inside = path.substr(i + 1, rb - i - 1);
      if (inside.empty()) throw ConfigError(origin + ": bad index in parameter path '" + path + "'");
      if (std::all_of(inside.begin(), inside.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        try {
          s.index = std::stoul(inside);
        } catch (const std::exception&) {
          throw ConfigError(origin + ": bad index in parameter path '" + path + "'");
        }
      } else {
        s.label = inside;
      }
      i = rb + 1;
    }
    steps.push_back(std::move(s));
    if (i == path.size()) break;
    if (path[i] != '.')
      throw ConfigError(origin + ": bad parameter path '" + path + "': expected '.' after '" + steps.back().key +
                        "' (name[index] ends a step)");
    if (++i == path.size()) throw ConfigError(origin + ": bad parameter path '" + path + "': empty name");
  }
  if (steps.size() < min_steps)
    throw ConfigError(origin + ": parameter path '" + path +
                      "' needs a section and a key, e.g. predictor.alpha or disturbance[0].size");
  return steps;
}

void insert_value(toml::table& t, const std::string& key, const ParamValue& v) {
  struct Visitor {
    toml::table& t;
    const std::string& key;
    void operator()(double x) const { t.insert_or_assign(key, x); }
    void operator()(std::int64_t x) const { t.insert_or_assign(key, x); }
    void operator()(bool x) const { t.insert_or_assign(key, x); }
    void operator()(const std::string& x) const { t.insert_or_assign(key, x); }
    void operator()(const std::vector<double>& x) const {
      toml::array a;
      for (double e : x) a.push_back(e);
      t.insert_or_assign(key, std::move(a));
    }
  };
  std::visit(Visitor{t, key}, v);
}

}  // namespace

namespace {

// A labelled entry's label: its `label`, or its plugin's name (as a choice axis names it).
std::string entry_label(const toml::table& entry) {
  return entry["label"].value<std::string>().value_or(entry["plugin"].value<std::string>().value_or(""));
}

std::string entry_labels(const toml::array& entries) {
  std::string out;
  for (const auto& e : entries)
    if (const toml::table* t = e.as_table()) out += (out.empty() ? "" : ", ") + entry_label(*t);
  return out;
}

// Turns each [LABEL] step into the index of the entry of that label (grid.predictor[KFP] →
// grid.predictor[1]), so that a path has one spelling and the grid finds what was set in its entry.
void index_labels(const toml::table& root, std::vector<PathStep>& steps, const std::string& origin) {
  const toml::table* t = &root;
  std::string prefix;  // the path up to this step, for messages
  for (auto& s : steps) {
    const toml::node* n = t ? t->get(s.key) : nullptr;
    prefix += (prefix.empty() ? "" : ".") + s.key;
    if (!s.label.empty()) {
      const toml::array* arr = n ? n->as_array() : nullptr;
      if (!arr || !arr->is_array_of_tables())
        throw ConfigError(origin + ": '" + prefix + "[" + s.label + "]': '" + prefix +
                          "' holds no labelled [[...]] entries to choose from");
      for (std::size_t i = 0; i < arr->size(); ++i)
        if (entry_label(*(*arr)[i].as_table()) == s.label) {
          if (s.index)  // two [[disturbance]] entries of one plugin, say
            throw ConfigError(origin + ": '" + prefix + "[" + s.label + "]': entries " + std::to_string(*s.index) +
                              " and " + std::to_string(i) + " are both \"" + s.label + "\"; name one by its index, " +
                              prefix + "[" + std::to_string(*s.index) + "]");
          s.index = i;
        }
      if (!s.index)
        throw ConfigError(origin + ": '" + prefix + "[" + s.label + "]': no entry labelled \"" + s.label +
                          "\" (the entries are " + entry_labels(*arr) + ")");
      s.label.clear();
    }
    if (s.index) prefix += "[" + std::to_string(*s.index) + "]";
    if (!n) return;
    if (s.index) {
      const toml::array* arr = n->as_array();
      t = arr && *s.index < arr->size() ? (*arr)[*s.index].as_table() : nullptr;
    } else {
      t = n->as_table();
    }
  }
}

// A --set (or [reduced]) inside a section that a plugin-choice axis
// replaces in every cell would change nothing: refused, with the way to set
// one choice's key.
void refuse_replaced_section(const toml::table& root, const std::vector<PathStep>& steps, const std::string& origin) {
  const std::string& section = steps.front().key;
  const toml::array* choices = root["grid"][section].as_array();
  if (steps.front().index || !choices || !choices->is_array_of_tables() || choices->empty()) return;
  std::string rest;
  for (std::size_t i = 1; i < steps.size(); ++i) rest += "." + steps[i].key;
  throw ConfigError(origin + ": [" + section + "] is replaced in every cell by a choice of the axis [[grid." + section +
                    "]] (" + entry_labels(*choices) + "), so this would change no cell; set it in one choice: --set " +
                    "grid." + section + "[LABEL]" + (rest.empty() ? ".key" : rest) + "=…, LABEL one of " +
                    entry_labels(*choices) + " (or its index, grid." + section + "[0]" +
                    (rest.empty() ? ".key" : rest) + ")");
}

// The table that holds the last step of `steps` (sections are made as needed).
toml::table& parent_table(toml::table& root, const std::vector<PathStep>& steps, const std::string& origin) {
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < steps.size(); ++i) {
    const auto& s = steps[i];
    toml::node* n = t->get(s.key);
    if (s.index) {
      toml::array* arr = n ? n->as_array() : nullptr;
      if (!arr || *s.index >= arr->size() || !(*arr)[*s.index].is_table()) {
        const std::size_t have = arr ? arr->size() : 0;
        throw ConfigError(origin + ": '" + s.key + "[" + std::to_string(*s.index) + "]' does not exist (the file has " +
                          std::to_string(have) + " [[" + s.key + "]] entries)");
      }
      t = (*arr)[*s.index].as_table();
    } else {
      if (!n) n = &t->insert_or_assign(s.key, toml::table{}).first->second;
      if (!n->is_table()) throw ConfigError(origin + ": '" + s.key + "' is not a section");
      t = n->as_table();
    }
  }
  return *t;
}

std::string canonical_path(const std::vector<PathStep>& steps) {
  std::string canonical;
  for (const auto& s : steps) {
    if (!canonical.empty()) canonical += '.';
    canonical += s.key;
    if (s.index) canonical += "[" + std::to_string(*s.index) + "]";
  }
  return canonical;
}

}  // namespace

void ExperimentDocument::set_value(const std::string& path, const ParamValue& value, const std::string& origin) {
  auto steps = split_path(path, origin);
  index_labels(impl_->root, steps, origin);
  refuse_replaced_section(impl_->root, steps, origin);
  if (steps.back().index)  // plant.delay[0] named plant.delay, and set it
    throw ConfigError(origin + ": '" + path + "': a parameter is not indexed; only the entries of an array of tables "
                      "are (e.g. disturbance[0].at)");
  insert_value(parent_table(impl_->root, steps, origin), steps.back().key, value);
  impl_->overrides[canonical_path(steps)] = origin;
}

namespace {

// Replaces the table at `path` (a section, or disturbance[i]) with `section`.
void set_section(ExperimentDocument::Impl& doc, const std::string& path, const toml::table& section,
                 const std::string& origin) {
  auto steps = split_path(path, origin, 1);
  index_labels(doc.root, steps, origin);
  refuse_replaced_section(doc.root, steps, origin);
  toml::table& parent = parent_table(doc.root, steps, origin);
  const PathStep& last = steps.back();
  toml::node* existing = parent.get(last.key);
  if (last.index) {  // one [[disturbance]] entry
    toml::array* arr = existing ? existing->as_array() : nullptr;
    if (!arr || *last.index >= arr->size() || !(*arr)[*last.index].is_table())
      throw ConfigError(origin + ": '" + last.key + "[" + std::to_string(*last.index) + "]' does not exist (the file has " +
                        std::to_string(arr ? arr->size() : 0) + " [[" + last.key + "]] entries)");
    *(*arr)[*last.index].as_table() = section;
  } else {
    if (existing && existing->is_array())
      throw ConfigError(origin + ": '" + last.key + "' holds [[" + last.key + "]] entries; replace one of them, e.g. " +
                        last.key + "[0]={…}");
    parent.insert_or_assign(last.key, section);
  }
  const std::string canonical = canonical_path(steps);
  // what the file said inside the section no longer applies
  for (auto it = doc.overrides.begin(); it != doc.overrides.end();)
    it = it->first.size() > canonical.size() && it->first.compare(0, canonical.size(), canonical) == 0 &&
                 (it->first[canonical.size()] == '.' || it->first[canonical.size()] == '[')
             ? doc.overrides.erase(it)
             : std::next(it);
  doc.overrides[canonical] = origin;
}

}  // namespace

std::optional<ParamValue> toml_to_value(const toml::node& n) {
  if (n.is_floating_point()) return ParamValue(n.as_floating_point()->get());
  if (n.is_integer()) return ParamValue(static_cast<std::int64_t>(n.as_integer()->get()));
  if (n.is_boolean()) return ParamValue(n.as_boolean()->get());
  if (n.is_string()) return ParamValue(n.as_string()->get());
  if (const toml::array* a = n.as_array()) {
    std::vector<double> v;
    for (const auto& e : *a) {
      if (e.is_floating_point())
        v.push_back(e.as_floating_point()->get());
      else if (e.is_integer())
        v.push_back(static_cast<double>(e.as_integer()->get()));
      else
        return std::nullopt;
    }
    return ParamValue(std::move(v));
  }
  return std::nullopt;
}

namespace {
// `inner` is `outer` or lies inside it (outer.key, outer[i]).
bool within(const std::string& inner, const std::string& outer) {
  return inner.size() >= outer.size() && inner.compare(0, outer.size(), outer) == 0 &&
         (inner.size() == outer.size() || inner[outer.size()] == '.' || inner[outer.size()] == '[');
}
}  // namespace

nlohmann::json toml_to_json(const toml::node& n) {
  if (n.is_string()) return n.as_string()->get();
  if (n.is_integer()) return n.as_integer()->get();
  if (n.is_floating_point()) return n.as_floating_point()->get();
  if (n.is_boolean()) return n.as_boolean()->get();
  if (const toml::table* t = n.as_table()) {
    nlohmann::json j = nlohmann::json::object();
    for (auto&& [k, v] : *t) j[std::string(k.str())] = toml_to_json(v);
    return j;
  }
  if (const toml::array* a = n.as_array()) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& v : *a) j.push_back(toml_to_json(v));
    return j;
  }
  return nullptr;
}

std::string origin_of(const ExperimentDocument::Impl& doc, const std::string& path, const toml::node* n) {
  // 1. an override of exactly this path, or of a section it lies in (a grid choice)
  if (const auto it = doc.overrides.find(path); it != doc.overrides.end()) return it->second;
  for (const auto& [p, origin] : doc.overrides)
    if (within(path, p)) return origin;
  // 2. where the node stands in the file
  if (n && n->source().begin.line > 0) return where_text(doc.display, n->source());
  if (doc.original) {
    const toml::node_view<const toml::node> v = doc.original->at_path(path);
    if (v && v.node()->source().begin.line > 0) return where_text(doc.display, v.node()->source());
  }
  // 3. an override inside this path (--set newsection.key=…)
  for (const auto& [p, origin] : doc.overrides)
    if (within(p, path)) return origin;
  return doc.display;
}

namespace {
// An override is one path and one value, as text (issue 24 §6): bytes that
// are not UTF-8 cannot be recorded in summary.json, and content after the
// value (a second key after a line break, which TOML would read and the
// override would drop while summary.json records the whole text as applied)
// is refused, naming the --set. `keys`: how many keys "v = VALUE" parsed
// into, or 0 when it did not parse (VALUE is then a bare word).
void check_override_text(const std::string& assignment, const std::string& value, std::size_t keys) {
  if (!is_utf8(assignment))
    throw ConfigError("--set " + shown_bytes(assignment) +
                      ": not UTF-8 text (the bytes shown as \\xNN); a path and a value are text");
  const bool control = std::any_of(value.begin(), value.end(), [](char c) {
    return (static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f;
  });
  if (keys > 1 || (keys == 0 && control))
    throw ConfigError("--set " + nlohmann::json(assignment).dump() +
                      ": the value has content after it (after a line break or a control character); one --set "
                      "sets one value, e.g. --set controller.kp=-0.5 --set controller.ti=3.0");
}
}  // namespace

void ExperimentDocument::set(const std::string& assignment) {
  const std::string origin = "--set " + assignment;
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(origin + ": expected path=value, e.g. --set predictor.alpha=0.5");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  ParamValue value = text;  // a bare word is a string
  try {
    const toml::table t = toml::parse("v = " + text);
    check_override_text(assignment, text, t.size());
    if (const toml::node* n = t.get("v")) {
      // an inline table replaces the whole section: --set 'predictor={plugin = "kfp", rw_over_rv = 0.01}'
      if (const toml::table* section = n->as_table()) return set_section(*impl_, path, *section, origin);
      auto v = toml_to_value(*n);
      if (!v)
        throw ConfigError(origin + ": the value must be a number, integer, bool, string or list of numbers, or an "
                                   "inline table that replaces a whole section, e.g. --set 'predictor={plugin = "
                                   "\"kfp\", rw_over_rv = 0.01}'");
      value = *v;
    }
  } catch (const toml::parse_error&) {
    check_override_text(assignment, text, 0);
  }
  set_value(path, value, origin);
}

void ExperimentDocument::apply_reduced() {
  const toml::node* n = impl_->root.get("reduced");
  if (!n) return;
  const toml::table* t = n->as_table();
  if (!t) throw ConfigError(origin_of(*impl_, "reduced", n) + ": reduced: expected a table of path = value");
  std::vector<std::pair<std::string, ParamValue>> sets;
  for (auto&& [k, v] : *t) {
    const std::string path(k.str());
    auto value = toml_to_value(v);
    if (!value) throw ConfigError(origin_of(*impl_, "reduced." + path, &v) + ": reduced." + path + ": expected a value");
    sets.emplace_back(path, *value);
  }
  for (const auto& [path, value] : sets)
    set_value(path, value, "[reduced] " + path + " at " + origin_of(*impl_, "reduced." + path, t->get(path)));
}

// ---------------------------------------------------------------------------
// Resolution

namespace {

class Resolver {
 public:
  Resolver(const ExperimentDocument::Impl& doc, const PluginRegistry& reg) : doc_(doc), reg_(reg) {}

  SourceLocation loc(const std::string& path, const toml::node* n) const { return {origin_of(doc_, path, n)}; }
  // An unknown key is reported at the key itself, where its position survived.
  SourceLocation loc(const std::string& path, const toml::key& k, const toml::node* n) const {
    const bool overridden = std::any_of(doc_.overrides.begin(), doc_.overrides.end(),
                                        [&](const auto& o) { return within(path, o.first); });
    if (!overridden && k.source().begin.line > 0) return {where_text(doc_.display, k.source())};
    return loc(path, n);
  }

  [[noreturn]] void fail(const SourceLocation& at, const std::string& path, const std::string& msg) const {
    throw ConfigError(at.text + ": " + path + ": " + msg);
  }

  // Validates `tbl` against `decls` (plus the `reserved` keys the caller handles).
  Params params(const toml::table& tbl, const std::string& path, const std::vector<ParamDecl>& decls,
                const std::string& owner, const std::vector<std::string>& reserved,
                std::map<std::string, SourceLocation>* key_at) const {
    // every key is one of these (the list itself is made for a message only: this runs for every cell)
    const auto known = [&](std::string_view key) {
      return std::find(reserved.begin(), reserved.end(), key) != reserved.end() ||
             std::any_of(decls.begin(), decls.end(), [&](const ParamDecl& d) { return d.name == key; });
    };
    refuse_unknown_keys(tbl, path, decls, owner, reserved, known);
    std::vector<std::pair<std::string, ParamValue>> values;
    values.reserve(decls.size());
    for (const auto& d : decls) {
      const std::string p = path + "." + d.name;
      const toml::node* n = tbl.get(d.name);
      if (!n) {
        if (d.required()) fail(loc(path, &tbl), p, "missing required parameter of " + owner + ": " + d.valid_description() +
                                                        (d.doc.empty() ? "" : " (" + d.doc + ")"));
        values.emplace_back(d.name, *d.default_value);
        continue;
      }
      if (key_at) (*key_at)[d.name] = loc(p, n);
      auto v = toml_to_value(*n);
      // integers are numbers too
      if (v && d.type == ParamType::number && std::holds_alternative<std::int64_t>(*v))
        v = static_cast<double>(std::get<std::int64_t>(*v));
      // a whole number written as 3.0 (or made by a grid's linspace) is an integer
      if (v && d.type == ParamType::integer && std::holds_alternative<double>(*v)) {
        const double x = std::get<double>(*v);
        if (x == std::floor(x) && std::fabs(x) < 9e15) v = static_cast<std::int64_t>(x);
      }
      const std::string problem = v ? d.check(*v) : "expected " + d.valid_description();
      if (!problem.empty()) fail(loc(p, n), p, problem);
      values.emplace_back(d.name, *v);
    }
    return Params(std::move(values));
  }

  // Every key of `tbl` is declared (or reserved); `known` tells which are.
  template <class Known>
  void refuse_unknown_keys(const toml::table& tbl, const std::string& path, const std::vector<ParamDecl>& decls,
                           const std::string& owner, const std::vector<std::string>& reserved, const Known& known) const {
    for (auto&& [k, v] : tbl) {
      if (known(k.str())) continue;
      const std::string key(k.str());
      std::vector<std::string> names = reserved;
      for (const auto& d : decls) names.push_back(d.name);
      std::string msg = "unknown parameter of " + owner;
      const std::string near = did_you_mean(key, names);
      if (!near.empty()) msg += "; did you mean '" + near + "'?";
      std::string valid;
      for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n;
      msg += " (valid: " + (valid.empty() ? std::string("none") : valid) + ")";
      // the plugin was switched by --set, and the file's keys were for the one it had
      if (const auto it = doc_.overrides.find(path + ".plugin");
          it != doc_.overrides.end() && it->second.rfind("--set ", 0) == 0 && !doc_.overrides.count(path + "." + key))
        msg += "; to switch plugins, replace the whole section: --set '" + path + "={plugin = \"" +
               tbl["plugin"].value<std::string>().value_or("...") + "\", …}'";
      fail(loc(path + "." + key, k, &v), path + "." + key, msg);
    }
  }

  // The keys of a section that a plugin-choice axis replaces in every cell:
  // its plugin exists and declares each of them (their values are never read).
  void check_replaced_section(const toml::table& tbl, const std::string& path, PluginKind kind) const {
    const toml::node* pn = tbl.get("plugin");
    if (!pn) {
      if (!tbl.empty()) (void)plugin_section(tbl, path, kind);  // keys of no plugin: "missing: name the … plugin"
      return;
    }
    if (!pn->is_string()) fail(loc(path + ".plugin", pn), path + ".plugin", "expected a string (a plugin name)");
    const PluginEntry* entry = nullptr;
    try {
      entry = &reg_.find(kind, pn->as_string()->get());
    } catch (const UnknownPluginError&) {
      (void)plugin_section(tbl, path, kind);  // names it, with a near miss
    }
    const std::string note = " (this [" + path + "] is replaced in every cell by a choice of [[grid." + path +
                             "]], and its keys are checked all the same)";
    try {
      refuse_unknown_keys(tbl, path, entry->params, std::string(to_string(kind)) + " '" + entry->name + "'", {"plugin"},
                          [&](std::string_view key) {  // a parameter, or its time in seconds (ti_s)
                            return key == "plugin" ||
                                   std::any_of(entry->params.begin(), entry->params.end(), [&](const ParamDecl& d) {
                                     return d.name == key || (!key.empty() && seconds_key_of(d) == key);
                                   });
                          });
    } catch (const ConfigError& e) {
      throw ConfigError(e.what() + note);
    }
  }

  PluginSpec plugin_section(const toml::table& tbl, const std::string& path, PluginKind kind) const {
    PluginSpec spec;
    spec.section = path;
    spec.at = loc(path, &tbl);
    const toml::node* pn = tbl.get("plugin");
    if (!pn) fail(spec.at, path + ".plugin", "missing: name the " + std::string(to_string(kind)) + " plugin, e.g. " +
                                                 example_names(kind));
    if (!pn->is_string()) fail(loc(path + ".plugin", pn), path + ".plugin", "expected a string (a plugin name)");
    const std::string name = pn->as_string()->get();
    try {
      spec.entry = &reg_.find(kind, name);
    } catch (const UnknownPluginError& e) {
      std::string msg = e.what();
      std::vector<std::string> names;
      for (auto* entry : reg_.of_kind(kind)) names.push_back(entry->name);
      const std::string near = did_you_mean(name, names);
      if (!near.empty()) msg += "; did you mean '" + near + "'?";
      fail(loc(path + ".plugin", pn), path + ".plugin", msg);
    }
    spec.params = params(tbl, path, spec.entry->params,
                         std::string(to_string(kind)) + " '" + spec.entry->name + "'", {"plugin"}, &spec.key_at);
    spec.key_at["plugin"] = loc(path + ".plugin", pn);
    return spec;
  }

  std::string example_names(PluginKind kind) const {
    std::string s;
    for (auto* e : reg_.of_kind(kind)) s += (s.empty() ? "" : ", ") + ("plugin = \"" + e->name + "\"");
    return s.empty() ? "plugin = \"...\"" : s;
  }

  const toml::table& section(const std::string& name, bool required) const {
    static const toml::table empty;
    const toml::node* n = doc_.root.get(name);
    if (!n) {
      if (required) fail(SourceLocation{doc_.display}, name, "missing required section [" + name + "]");
      return empty;
    }
    if (!n->is_table()) fail(loc(name, n), name, "expected a section [" + name + "]");
    return *n->as_table();
  }

  Experiment resolve() const;
  // The plant's sample time in seconds (0: none), from an instance built to ask it.
  double plant_sample_time() const;
  // [model] from = "<form>": the design model sampled from a continuous model of its own
  ArxModel continuous_design_model(const toml::table& mt, const PluginSpec& plant,
                                   const std::optional<ArxModel>& plant_model) const;

 private:
  const ExperimentDocument::Impl& doc_;
  const PluginRegistry& reg_;
};

const std::vector<std::string> known_sections = {"experiment", "plant",       "model",   "predictor", "controller",
                                                 "setpoint",   "disturbance", "metrics", "grid",      "plot",
                                                 "expect",     "reduced",     "tune"};

// The declarations of the host's own sections, built once: every grid cell
// resolves against them.
const std::vector<ParamDecl>& experiment_decls() {
  static const std::vector<ParamDecl> decls = {
      ParamDecl::string("name", "").written("name").describe("experiment name; outputs go to out/<name> (default: the file name)"),
      ParamDecl::integer("samples").written("horizon T").range(1, max_samples).in_unit("samples").describe("horizon T"),
      // any integer ≥ 0 of TOML's 64 bits is a seed: std::uint64_t holds it
      ParamDecl::integer("seed", 1).written("seed").at_least(0).describe("experiment seed; every run's stream derives from it"),
      ParamDecl::integer("replicates", 1).written("replicates").range(1, max_replicates).describe("Monte Carlo runs per grid cell"),
      ParamDecl::string("description", "").describe("free text for reports"),
      ParamDecl::string("figure", "").describe("the paper's figure this reproduces, e.g. \"Fig. 4\""),
      ParamDecl::string("caption", "").describe("the paper's caption, shown beside the plots"),
      ParamDecl::boolean("common_random_numbers", false)
          .describe("give every grid cell the same noise for a replicate (sharper comparisons)"),
      ParamDecl::string("method", "monte-carlo", {"monte-carlo", "exact", "both"})
          .describe("monte-carlo: simulate every cell; exact: analyse linear cells exactly and simulate none of "
                    "them; both: simulate and analyse, and check one against the other"),
      ParamDecl::number("divergence_bound", 0.0)
          .at_least(0.0)
          .describe("a run whose |y| or |u| passes this has diverged (0: 10^6 × max(1, |y*|, |ξ|) over the run)"),
      ParamDecl::boolean("keep_runs", true)
          .describe("keep every run's metrics (cells.csv: a row per run); false: per-cell aggregates only "
                    "(default: true up to 10^6 runs, false beyond)")};
  return decls;
}

const std::vector<ParamDecl>& model_decls() {
  static const std::vector<ParamDecl> decls = {
      ParamDecl::number("gain_factor", 1.0).written("model gain factor").above(0.0).describe("design-model gain ÷ plant gain (Figs. 16-17: 0.8)"),
      ParamDecl::number_list("a", std::vector<double>{}).written("model a₁ … a_n").describe("override A(q⁻¹) coefficients a1 … an"),
      ParamDecl::number_list("b", std::vector<double>{}).written("model b₁ … b_n").describe("override B'(q⁻¹) coefficients b1 … bn"),
      ParamDecl::integer("delay", -1).written("model delay d").range(-1, max_delay).in_unit("samples").describe("override d (-1: the plant's)"),
      ParamDecl::number("disturbance_gain", 0.0).written("model disturbance gain c").describe("override c (0: the plant's)")};
  return decls;
}

const std::vector<ParamDecl>& metrics_decls() {
  static const std::vector<ParamDecl> decls = {
      ParamDecl::integer("start", 0).written("window start").range(0, max_samples).in_unit("samples").describe("first sample of the metrics window"),
      ParamDecl::integer("end", -1).written("window end").range(-1, max_samples).in_unit("samples").describe("one past the last (-1: horizon)"),
      ParamDecl::integer("offset_samples", 50).written("offset window N").range(1, max_samples).in_unit("samples").describe(
          "N: offset = mean of y* − y over the window's last N samples")};
  return decls;
}

// [model] with from = "<form>": the keys every form shares; the form's own
// follow (continuous_form_parameters, the plant plugin of that name's).
std::vector<ParamDecl> model_from_decls() {
  return {ParamDecl::string("from", std::nullopt, continuous_forms())
              .written("model form")
              .describe("a continuous model of the design's own, sampled like the plant"),
          ParamDecl::number("gain_factor", 1.0).written("model gain factor").above(0.0).describe("design-model gain ÷ the form's gain K"),
          ParamDecl::number("disturbance_gain", 0.0).written("model disturbance gain c").describe("override c (0: the plant's)"),
          ParamDecl::number("ts", 0.0).written("model T_s").at_least(0.0).in_unit("s").describe(
              "sample time (0: the plant's; needed when the plant has none)")};
}

}  // namespace

std::vector<SectionDecl> section_declarations() {
  std::vector<SectionDecl> out = {
      {"experiment", "What to run: the horizon, the seed, the replicates, and how cells are evaluated",
       experiment_decls(), "", {}},
      {"model", "The design model the predictor and controller see: the plant's, unless a mismatch is declared",
       model_decls(), "", {}},
      {"model",
       "A design model of its own, sampled from a continuous form at the loop's sample time: these keys and the "
       "form's own, which are the parameters of the plant plugin of that name ([plugins.md](plugins.md)); when the plant is of "
       "the same form, its values are their defaults",
       model_from_decls(), "[model] from = \"…\"", {}},
      {"metrics", "The window over which every run's metrics are computed", metrics_decls(), "", {}}};
  for (SectionDecl& s : out)
    for (const HostTimeKey& k : host_time_keys())
      if (s.heading.empty() && s.name == k.section) s.seconds_keys.emplace_back(k.seconds_key, k.key);
  return out;
}

namespace {

// An instance's answer to "are you linear?", asked once, where the
// instance is built to check its parameters.
std::shared_ptr<const Linearity> linearity_of(const PluginSpec& spec, const PluginBase& instance) {
  const std::string who = std::string(to_string(spec.entry->kind)) + " '" + spec.entry->name + "'";
  return std::make_shared<const Linearity>(guard_plugin_call(who, [&] { return instance.linearity(); }));
}

Experiment Resolver::resolve() const {
  for (auto&& [k, v] : doc_.root) {
    const std::string key(k.str());
    if (std::find(known_sections.begin(), known_sections.end(), key) != known_sections.end()) continue;
    std::string msg = "unknown section";
    const std::string near = did_you_mean(key, known_sections);
    if (!near.empty()) msg += "; did you mean [" + near + "]?";
    msg += " (valid: experiment, plant, model, predictor, controller, setpoint, [[disturbance]], metrics, grid, "
           "[[plot]], [[expect]], reduced, tune)";
    fail(loc(key, k, &v), key, msg);
  }
  Experiment e;
  e.file = doc_.file;
  {
    const toml::table& ex = section("experiment", true);
    const Params p = params(ex, "experiment", experiment_decls(), "[experiment]", {}, nullptr);
    e.name = p.string("name");
    const toml::node* given = ex.get("name");
    if (!given) e.name = doc_.file.empty() ? std::string("experiment") : doc_.file.stem().string();
    // the name becomes the output folder out/<name>: a name, never a path
    if (const std::string why = output_name_problem(e.name); !why.empty())
      fail(given ? loc("experiment.name", given) : SourceLocation{doc_.display}, "experiment.name",
           (given ? "" : "(the file's name, as [experiment] has none) ") +
               nlohmann::json(e.name).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
               " is not a name: " + why + "; the name becomes the output folder out/<name>, so use letters, digits, "
               "spaces and punctuation other than / and \\, not starting with '.', at most 100 bytes (e.g. name = "
               "\"smith-pi\")");
    e.samples = p.integer("samples");
    e.seed = static_cast<std::uint64_t>(p.integer("seed"));
    e.replicates = p.integer("replicates");
    e.description = p.string("description");
    e.common_random_numbers = p.boolean("common_random_numbers");
    e.figure = p.string("figure");
    e.caption = p.string("caption");
    const std::string method = p.string("method");
    e.method = method == "exact" ? Experiment::Method::exact
             : method == "both"  ? Experiment::Method::both
                                 : Experiment::Method::monte_carlo;
    e.divergence_bound = p.number("divergence_bound");
    if (ex.get("keep_runs")) e.keep_runs = p.boolean("keep_runs");
  }
  e.plant = plugin_section(section("plant", true), "plant", PluginKind::plant);
  e.predictor = plugin_section(section("predictor", true), "predictor", PluginKind::predictor);
  e.controller = plugin_section(section("controller", true), "controller", PluginKind::controller);
  if (const toml::node* dn = doc_.root.get("disturbance")) {
    const toml::array* arr = dn->as_array();
    if (!arr || !arr->is_array_of_tables())
      fail(loc("disturbance", dn), "disturbance", "expected [[disturbance]] entries (an array of tables)");
    for (std::size_t i = 0; i < arr->size(); ++i)
      e.disturbances.push_back(plugin_section(*(*arr)[i].as_table(), "disturbance[" + std::to_string(i) + "]",
                                              PluginKind::disturbance));
  }
  {
    const toml::table& sp = section("setpoint", false);
    for (auto&& [k, v] : sp) {
      const std::string key(k.str());
      if (key == "initial" || key == "steps") continue;
      const std::string near = did_you_mean(key, {"initial", "steps"});
      fail(loc("setpoint." + key, &v), "setpoint." + key,
           "unknown key" + (near.empty() ? std::string() : "; did you mean '" + near + "'?") +
               " (valid: initial, steps)");
    }
    // y* is read by the controller: a non-finite one is the file's mistake, not a failed run of the controller's
    if (const toml::node* n = sp.get("initial")) {
      if (!n->is_number() || !std::isfinite(n->value<double>().value_or(0.0)))
        fail(loc("setpoint.initial", n), "setpoint.initial", "expected a finite number");
      e.setpoint_initial = n->value<double>().value_or(0.0);
    }
    if (const toml::node* n = sp.get("steps")) {
      const toml::array* arr = n->as_array();
      if (!arr) fail(loc("setpoint.steps", n), "setpoint.steps", "expected a list like [{ at = 10, value = 1.0 }]");
      for (std::size_t i = 0; i < arr->size(); ++i) {
        const std::string p = "setpoint.steps[" + std::to_string(i) + "]";
        const toml::table* st = (*arr)[i].as_table();
        if (!st) fail(loc(p, &(*arr)[i]), p, "expected { at = <sample>, value = <number> }");
        const auto at = (*st)["at"].value_exact<std::int64_t>();
        const auto* vn = st->get("value");
        for (auto&& [sk, sv] : *st) {
          const std::string key(sk.str());
          if (key != "at" && key != "value")
            fail(loc(p, &sv), p + "." + key, "unknown key (valid: at, value)");
        }
        if (!at || !(*st)["at"].is_integer() || *at < 0 || *at > max_samples)
          fail(loc(p, st), p + ".at", "expected an integer sample index in [0, " + std::to_string(max_samples) + "]");
        if (!vn || !vn->is_number() || !std::isfinite(vn->value<double>().value_or(0.0)))
          fail(loc(p, st), p + ".value", "expected a finite number");
        e.setpoint_steps.push_back({static_cast<long>(*at), vn->value<double>().value_or(0.0)});
      }
      std::stable_sort(e.setpoint_steps.begin(), e.setpoint_steps.end(),
                       [](const auto& a, const auto& b) { return a.at < b.at; });
    }
  }
  {
    const Params p = params(section("metrics", false), "metrics", metrics_decls(), "[metrics]", {}, nullptr);
    e.metrics.start = p.integer("start");
    e.metrics.end = p.integer("end");
    e.metrics.offset_samples = p.integer("offset_samples");
    const long end = e.metrics.end < 0 ? e.samples : e.metrics.end;
    if (end > e.samples || e.metrics.start >= end)
      fail(loc("metrics", doc_.root.get("metrics")), "metrics",
           "the window [start, end) = [" + std::to_string(e.metrics.start) + ", " + std::to_string(end) +
               ") must be non-empty and within the horizon of " + std::to_string(e.samples) + " samples");
  }

  // The plant, built once: its own checks, and its model as the default design model.
  const RandomStream probe(0);
  std::optional<ArxModel> plant_model;
  try {
    auto plant = PluginRegistry::create<Plant>(*e.plant.entry, BuildContext{e.plant.params, nullptr, probe, e.samples});
    plant_model = plant->model();
    e.plant.linearity = linearity_of(e.plant, *plant);
    e.sample_time_s = plant_model ? plant_model->ts : 0.0;
  } catch (const ParamError& err) {
    fail(e.plant.where(err.param()), "plant." + err.param(), err.what());
  } catch (const Error& err) {
    fail(e.plant.at, "plant", err.what());
  } catch (...) {  // its model() or linearity, which no guard wraps
    fail(e.plant.at, "plant", who(e.plant) + ": " + current_exception_text());
  }
  if (const toml::table& model_section = section("model", false); model_section.contains("from")) {
    e.design_model = continuous_design_model(model_section, e.plant, plant_model);
  } else {
    const toml::table& mt = section("model", false);
    std::map<std::string, SourceLocation> at;
    const Params p = params(mt, "model", model_decls(), "[model]", {}, &at);
    auto model_loc = [&](const std::string& key) { return at.count(key) ? at[key] : loc("model", &mt); };
    const bool overrides_all = !p.numbers("a").empty() && !p.numbers("b").empty() && p.integer("delay") >= 0;
    if (!plant_model && !overrides_all)
      fail(loc("model", &mt), "model",
           "plant '" + e.plant.entry->name + "' has no ARX model to default to; give model.a, model.b and model.delay");
    ArxModel m = plant_model.value_or(ArxModel{});
    if (!p.numbers("a").empty()) m.a = p.numbers("a");
    if (!p.numbers("b").empty()) m.b = p.numbers("b");
    if (p.integer("delay") >= 0) m.delay = static_cast<int>(p.integer("delay"));
    if (p.number("disturbance_gain") != 0.0) m.disturbance_gain = p.number("disturbance_gain");
    m = m.with_gain_factor(p.number("gain_factor"));
    try {
      m.validate();
      // a plant of a user's may report any model: the engine and the predictors hold d + 1 predictions
      // and (n + d)² covariances
      if (m.delay > max_delay)
        throw ParamError("delay", "a delay of " + std::to_string(m.delay) + " samples; delaylab simulates d ≤ " +
                                      std::to_string(max_delay));
      if (m.a.size() > static_cast<std::size_t>(max_order))
        throw ParamError("a", "an order of " + std::to_string(m.a.size()) + "; delaylab simulates n ≤ " +
                                  std::to_string(max_order));
      if (!std::isfinite(m.disturbance_gain)) throw ParamError("disturbance_gain", "c must be finite");
    } catch (const ParamError& err) {
      fail(model_loc(err.param()), "model." + err.param(), err.what());
    }
    e.design_model = m;
  }

  // Every other plugin, built once, so its own checks run before anything does.
  auto probe_build = [&](PluginSpec& spec, auto tag) {
    using Interface = typename decltype(tag)::type;
    try {
      const ArxModel* model = (spec.entry->kind == PluginKind::predictor || spec.entry->kind == PluginKind::controller)
                                  ? &e.design_model
                                  : nullptr;
      auto inst = PluginRegistry::create<Interface>(*spec.entry, BuildContext{spec.params, model, probe, e.samples});
      spec.linearity = linearity_of(spec, *inst);
      if constexpr (std::is_same_v<Interface, Predictor>) {
        spec.extra_signals = inst->extra_signals();
        spec.extra_labels = inst->extra_labels();
        // they become trace columns and CSV headers beside the engine's own: each name once
        std::set<std::string> names(loop_signal_names.begin(), loop_signal_names.end());
        for (const std::string& name : spec.extra_signals)
          if (name.empty() || !names.insert(name).second)
            throw Error(who(spec) + ": its extra signal '" + name + "' is " +
                        (name.empty() ? std::string("unnamed")
                                      : "named like another column of the trace (t, y, y_true, y_sp, u, xi, yhat "
                                        "and its other extra signals)") +
                        "; the plugin must rename it");
      }
      return inst;
    } catch (const ParamError& err) {
      fail(spec.where(err.param()), spec.section + "." + err.param(), err.what());
    } catch (const Error& err) {
      fail(spec.at, spec.section, err.what());
    } catch (...) {  // its linearity or extra signals, which no guard wraps
      fail(spec.at, spec.section, who(spec) + ": " + current_exception_text());
    }
  };
  struct P { using type = Predictor; };
  struct C { using type = Controller; };
  struct D { using type = Disturbance; };
  for (auto& d : e.disturbances) probe_build(d, D{});
  auto pred = probe_build(e.predictor, P{});
  auto ctrl = probe_build(e.controller, C{});
  for (const auto& name : loop_signal_names) e.signals.emplace_back(name);
  for (const auto& name : pred->extra_signals()) e.signals.push_back(name);
  const int need = ctrl->needs_horizon_from(e.design_model.delay);
  if (pred->first_horizon() > need)
    fail(e.controller.where("plugin"), "controller.plugin",
         "controller '" + e.controller.entry->name + "' needs the predictions ŷ(t+i|t) for i = " + std::to_string(need) +
             " … " + std::to_string(e.design_model.delay) + ", but predictor '" + e.predictor.entry->name +
             "' provides only i ≥ " + std::to_string(pred->first_horizon()) +
             "; choose a predictor that provides the whole horizon (smith, kfp, mkfp)");
  return e;
}

double Resolver::plant_sample_time() const {
  const PluginSpec plant = plugin_section(section("plant", true), "plant", PluginKind::plant);
  const RandomStream probe(0);
  const long samples = static_cast<long>(whole_number(section("experiment", false)["samples"].node()).value_or(0));
  try {
    const auto instance = PluginRegistry::create<Plant>(*plant.entry, BuildContext{plant.params, nullptr, probe, samples});
    const std::optional<ArxModel> m = instance->model();
    return m ? m->ts : 0.0;
  } catch (const ParamError& err) {
    fail(plant.where(err.param()), "plant." + err.param(), err.what());
  } catch (const Error& err) {
    fail(plant.at, "plant", err.what());
  } catch (...) {
    fail(plant.at, "plant", who(plant) + ": " + current_exception_text());
  }
}

// The form's parameters default to the plant's when the plant is of the
// same form, so that `[model] from = "fopdt"` with `theta = 6.0` is the
// plant with another dead time. The model is sampled at the plant's Ts.
ArxModel Resolver::continuous_design_model(const toml::table& mt, const PluginSpec& plant,
                                           const std::optional<ArxModel>& plant_model) const {
  const toml::node* fn = mt.get("from");
  std::vector<ParamDecl> decls = model_from_decls();
  const ParamDecl from_decl = decls.front();
  const std::optional<ParamValue> given = toml_to_value(*fn);
  if (const std::string problem = given ? from_decl.check(*given) : "expected " + from_decl.valid_description();
      !problem.empty())
    fail(loc("model.from", fn), "model.from", problem);
  const std::string form = std::get<std::string>(*given);
  for (ParamDecl d : continuous_form_parameters(form)) {
    if (plant.entry->name == form && plant.params.has(d.name)) d.default_value = plant.params.value(d.name);
    decls.push_back(std::move(d));
  }
  std::map<std::string, SourceLocation> at;
  const Params p = params(mt, "model", decls, "[model] from = \"" + form + "\"", {}, &at);
  auto model_loc = [&](const std::string& key) { return at.count(key) ? at[key] : loc("model", &mt); };
  const double plant_ts = plant_model ? plant_model->ts : 0.0;
  double ts = p.number("ts");
  if (ts > 0.0 && plant_ts > 0.0 && ts != plant_ts)
    fail(model_loc("ts"), "model.ts",
         format_value(ts) + " s: the design model is sampled at the loop's sample time, the plant's Ts = " +
             format_value(plant_ts) + " s; leave model.ts out");
  if (ts == 0.0) ts = plant_ts;
  if (ts == 0.0)
    fail(model_loc("ts"), "model.ts",
         "plant '" + plant.entry->name + "' has no sample time: give ts, the loop's sample time in seconds");
  ArxModel m;
  try {
    m = sample_zoh(continuous_form_model(form, p), ts);
  } catch (const ParamError& err) {
    fail(model_loc(err.param()), "model." + err.param(), err.what());
  }
  m.disturbance_gain = p.number("disturbance_gain") != 0.0 ? p.number("disturbance_gain")
                       : plant_model                       ? plant_model->disturbance_gain
                                                           : 1.0;
  m = m.with_gain_factor(p.number("gain_factor"));
  try {
    m.validate();
  } catch (const ParamError& err) {
    fail(model_loc(err.param()), "model." + err.param(), err.what());
  }
  return m;
}

}  // namespace

double plant_sample_time(const ExperimentDocument::Impl& doc, const PluginRegistry& registry) {
  return Resolver(doc, registry).plant_sample_time();
}

void ExperimentDocument::check_replaced_sections(const PluginRegistry& registry) const {
  const toml::table* grid = impl_->root["grid"].as_table();
  if (!grid) return;
  const Resolver resolver(*impl_, registry);
  for (const auto& [section, kind] : {std::pair{"plant", PluginKind::plant}, std::pair{"predictor", PluginKind::predictor},
                                      std::pair{"controller", PluginKind::controller}}) {
    const toml::array* choices = (*grid)[section].as_array();
    const toml::table* replaced = impl_->root[section].as_table();
    if (choices && choices->is_array_of_tables() && !choices->empty() && replaced)
      resolver.check_replaced_section(*replaced, section, kind);
  }
}

Experiment ExperimentDocument::resolve(const PluginRegistry& registry) const {
  if (const auto in_samples = with_times_in_samples(*impl_, registry)) return Resolver(*in_samples, registry).resolve();
  return Resolver(*impl_, registry).resolve();
}

std::vector<double> Experiment::setpoint_trajectory() const {
  const std::size_t len = static_cast<std::size_t>(samples) + static_cast<std::size_t>(design_model.delay) + 2;
  std::vector<double> sp(len, setpoint_initial);
  for (const auto& s : setpoint_steps)
    for (std::size_t t = static_cast<std::size_t>(s.at); t < len; ++t) sp[t] = s.value;
  return sp;
}

nlohmann::json param_value_json(const ParamValue& v) {
  // JSON has no infinity: write non-finite numbers as TOML writes them
  if (const double* x = std::get_if<double>(&v); x && !std::isfinite(*x)) return format_value(v);
  return std::visit([](const auto& x) { return nlohmann::json(x); }, v);
}

namespace {
nlohmann::json plugin_json(const PluginSpec& s) {
  nlohmann::json j;
  j["plugin"] = s.entry->name;
  j["version"] = s.entry->version;
  nlohmann::json p = nlohmann::json::object();
  for (const auto& [k, v] : s.params.entries()) p[k] = param_value_json(v);
  j["params"] = p;
  return j;
}
}  // namespace

nlohmann::json Experiment::to_json() const {
  nlohmann::json j;
  j["experiment"] = {{"name", name},         {"samples", samples},        {"seed", seed},
                     {"replicates", replicates}, {"description", description}, {"file", shown_bytes(file.string())},
                     {"method", method == Method::exact ? "exact" : method == Method::both ? "both" : "monte-carlo"},
                     {"divergence_bound", divergence_bound}};
  j["plant"] = plugin_json(plant);
  j["model"] = {{"a", design_model.a},
                {"b", design_model.b},
                {"delay", design_model.delay},
                {"disturbance_gain", design_model.disturbance_gain}};
  j["experiment"]["sample_time_s"] = sample_time_s > 0.0 ? nlohmann::json(sample_time_s) : nlohmann::json(nullptr);
  j["predictor"] = plugin_json(predictor);
  j["controller"] = plugin_json(controller);
  j["disturbance"] = nlohmann::json::array();
  for (const auto& d : disturbances) j["disturbance"].push_back(plugin_json(d));
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : setpoint_steps) steps.push_back({{"at", s.at}, {"value", s.value}});
  j["setpoint"] = {{"initial", setpoint_initial}, {"steps", steps}};
  j["metrics"] = {{"start", metrics.start}, {"end", metrics.end < 0 ? samples : metrics.end},
                  {"offset_samples", metrics.offset_samples}};
  return j;
}

}  // namespace delaylab
