#include "loader.hpp"

#include "elf_symbols.hpp"

#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/dll/shared_library.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>

namespace delaylab {

class LoadedLibrary {
 public:
  boost::dll::shared_library lib;
};

namespace fs = std::filesystem;

std::string current_exception_text() {
  try {
    throw;
  } catch (const std::exception& e) {
    return e.what();
  } catch (const char* text) {
    return text ? text : "a null C string";
  } catch (const std::string& text) {
    return text;
  } catch (...) {
    return "it threw something that is not a std::exception (e.g. `throw 42;`)";
  }
}

const ParamDecl* PluginEntry::param(std::string_view n) const {
  for (const auto& p : params)
    if (p.name == n) return &p;
  return nullptr;
}

std::vector<fs::path> PluginRegistry::search_path(const std::vector<fs::path>& extra) {
  std::vector<fs::path> out;
  std::error_code ec;
  const fs::path exe = boost::dll::program_location(ec);
  fs::path own = ec ? fs::path{} : exe.parent_path().parent_path() / DELAYLAB_PLUGIN_SUBDIR;
  if (!own.empty() && fs::is_directory(own, ec))
    out.push_back(own);
  else
    out.emplace_back(DELAYLAB_INSTALL_PLUGIN_DIR);  // a host program outside our tree
  if (const char* env = std::getenv("DELAYLAB_PLUGIN_PATH")) {
    std::string_view s(env);
    while (!s.empty()) {
      const auto colon = s.find(':');
      const std::string_view part = s.substr(0, colon);
      if (!part.empty()) out.emplace_back(std::string(part));
      if (colon == std::string_view::npos) break;
      s.remove_prefix(colon + 1);
    }
  }
  for (const auto& p : extra) {
    if (!fs::exists(p, ec))
      throw PluginLoadError(p.string() + ": --plugin-path names no folder or library");
    out.push_back(p);
  }
  return out;
}

namespace {

// What is wrong with a path that is not a regular file (after symlinks), or
// empty if it is one.
std::string not_a_regular_file(const fs::path& p) {
  std::error_code ec;
  const fs::file_status st = fs::status(p, ec);
  if (ec) {
    std::error_code link_ec;
    if (fs::is_symlink(fs::symlink_status(p, link_ec)))
      return "a symbolic link that does not lead to a file (" + ec.message() + ")";  // dangling, or a loop
    return "cannot be read (" + ec.message() + ")";
  }
  switch (st.type()) {
    case fs::file_type::regular: return {};
    case fs::file_type::directory: return "a folder, not a library file";
    case fs::file_type::fifo: return "a FIFO, not a library file";
    case fs::file_type::socket: return "a socket, not a library file";
    default: return "not a regular file";
  }
}

// The *.so entries of a folder, sorted; problems reading it go to `warnings`.
std::vector<fs::path> libraries_in(const fs::path& dir, std::vector<std::string>& warnings) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".so") files.push_back(it->path());
  if (ec) warnings.push_back(dir.string() + ": cannot read the plugin folder (" + ec.message() + ")");
  std::sort(files.begin(), files.end());
  return files;
}

// Why a library in `dir` (or the library `file`) may have been put there
// by someone else ("" if not), as ssh asks of its keys: a folder or file
// that anyone can write to (mode o+w, a folder without the sticky bit), or
// one owned by another user than the one running delaylab (root aside).
std::string writable_by_others(const fs::path& p, bool folder) {
  struct stat st{};
  if (::stat(p.c_str(), &st) != 0) return "";  // what cannot be read is reported where it is read
  const bool sticky = folder && (st.st_mode & S_ISVTX);
  char mode[8];
  std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
  const std::string what = folder ? "the plugin folder " : "the plugin library ";
  if ((st.st_mode & S_IWOTH) && !sticky)
    return what + p.string() + " can be written by anyone (mode " + mode + "): its code could be anyone's; chmod o-w it";
  if (st.st_uid != ::geteuid() && st.st_uid != 0)
    return what + p.string() + " belongs to another user (uid " + std::to_string(st.st_uid) +
           "): its code could be theirs; use a folder of your own";
  return "";
}

// What is wrong with a plugin's name or parameter declarations ("" if
// nothing): what an experiment file, `describe` and the reports rely on.
std::string declaration_problem(const PluginEntry& entry) {
  const auto printable = [](const std::string& s) {
    return std::none_of(s.begin(), s.end(), [](unsigned char c) { return c < 0x20 || c == 0x7f || c == ' '; });
  };
  const std::string& name = entry.name;
  if (name.empty()) return "the plugin's name is empty";
  if (name.find_first_of("/\\") != std::string::npos || name.front() == '.' || !printable(name))
    return "the plugin's name '" + name + "' is path-like or has a space or control character; a name is a word, as in "
           "plugin = \"" + std::string(to_string(entry.kind)) + "_name\"";
  std::set<std::string> seen;
  for (const ParamDecl& p : entry.params) {
    const std::string at = "parameter '" + p.name + "'";
    if (p.name.empty()) return "a parameter has an empty name";
    if (p.name.find('.') != std::string::npos || !printable(p.name))
      return at + ": a name with a dot, a space or a control character cannot be written as one key (or with --set)";
    if (p.name == "plugin") return at + ": 'plugin' is the key that names the plugin in its section";
    if (!seen.insert(p.name).second) return at + " is declared twice";
    if (p.type < ParamType::number || p.type > ParamType::number_list) return at + ": a type that is not a ParamType";
    if (p.min && p.max && *p.min > *p.max)
      return at + ": its range is empty (at least " + format_value(*p.min) + ", at most " + format_value(*p.max) + ")";
    if (p.type != ParamType::string && !p.choices.empty()) return at + ": choices are for string parameters";
    if (p.default_value)
      if (const std::string why = p.check(*p.default_value); !why.empty())
        return at + ": its default " + format_value(*p.default_value) + " does not fit its own declaration (" + why + ")";
    if (p.example)
      if (const std::string why = p.check(*p.example); !why.empty())
        return at + ": its example " + format_value(*p.example) + " does not fit its own declaration (" + why + ")";
  }
  return "";
}

}  // namespace

PluginRegistry PluginRegistry::discover(const std::vector<fs::path>& path) {
  PluginRegistry reg;
  reg.searched_ = path;
  std::set<fs::path> seen;
  auto warn = [&](const std::string& msg) {  // once, though a folder be given twice
    if (std::find(reg.warnings_.begin(), reg.warnings_.end(), msg) == reg.warnings_.end())
      reg.warnings_.push_back(msg);
  };
  // A library named on the path must load; one found in a folder that does
  // not is skipped with a warning, so that one stray file does not stop
  // every command. Two plugins of one name are an error either way.
  auto consider = [&](const fs::path& file, bool named) {
    const std::string problem = not_a_regular_file(file);
    std::error_code ec;
    const fs::path canonical = problem.empty() ? fs::canonical(file, ec) : fs::path{};
    if (!problem.empty() || ec) {
      const std::string msg = file.string() + ": " + (problem.empty() ? ec.message() : problem);
      if (named) throw PluginLoadError(msg);
      warn(msg + "; skipped");
      return;
    }
    if (!seen.insert(canonical).second) return;  // reached before (folder given twice, a symlink)
    for (const auto& [where, folder] : {std::pair{canonical.parent_path(), true}, std::pair{canonical, false}})
      if (const std::string unsafe = writable_by_others(where, folder); !unsafe.empty()) {
        if (named) throw PluginLoadError(file.string() + ": " + unsafe + "; not loaded");
        warn(file.string() + ": " + unsafe + "; skipped");
        return;
      }
    std::unique_ptr<PluginEntry> entry;
    try {
      entry = read_plugin(file);
    } catch (const PluginLoadError& e) {
      if (named) throw;
      warn(std::string(e.what()) + "; skipped");
      return;
    }
    reg.add(std::move(entry));
  };
  for (const auto& p : path) {
    std::error_code ec;
    const fs::file_status st = fs::status(p, ec);
    if (fs::is_directory(st)) {
      if (const std::string unsafe = writable_by_others(p, true); !unsafe.empty()) {
        warn(unsafe + "; its libraries are not loaded");
        continue;
      }
      std::vector<std::string> unreadable;
      for (const auto& f : libraries_in(p, unreadable)) consider(f, false);
      for (const auto& w : unreadable) warn(w);
    } else if (fs::exists(st)) {
      consider(p, true);
    } else {
      // search_path() refuses a --plugin-path that does not exist
      warn(p.string() + ": no such plugin folder or library (" + (ec ? ec.message() : "does not exist") + ")");
    }
  }
  return reg;
}

void PluginRegistry::load_file(const fs::path& file) {
  const std::string problem = not_a_regular_file(file);
  if (!problem.empty()) throw PluginLoadError(file.string() + ": " + problem);
  add(read_plugin(file));
}

std::unique_ptr<PluginEntry> PluginRegistry::read_plugin(const fs::path& file) {
  // The descriptor symbol is looked for in the file before it is loaded:
  // loading runs the library's constructors, which a library that is no
  // plugin must not get to do.
  bool has_descriptor = false;
  try {
    has_descriptor = elf_exports_symbol(file, descriptor_symbol);
  } catch (const std::exception& e) {
    throw PluginLoadError(file.string() + ": not a loadable library (" + e.what() + ")");
  }
  if (!has_descriptor)
    throw PluginLoadError(file.string() + ": not a delaylab plugin: no '" + std::string(descriptor_symbol) +
                          "' symbol (build it with delaylab_add_plugin and DELAYLAB_PLUGIN)");
  auto loaded = std::make_shared<LoadedLibrary>();
  try {
    loaded->lib.load(file, boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local);
  } catch (const std::exception& e) {
    throw PluginLoadError(file.string() + ": not a loadable library (" + e.what() + ")");
  }
  if (!loaded->lib.has(descriptor_symbol))
    throw PluginLoadError(file.string() + ": not a delaylab plugin: no '" + std::string(descriptor_symbol) +
                          "' symbol (build it with delaylab_add_plugin and DELAYLAB_PLUGIN)");
  const auto get = loaded->lib.get<const PluginDescriptor*()>(descriptor_symbol);
  const PluginDescriptor* d = get();
  if (d == nullptr || d->magic != descriptor_magic)
    throw PluginLoadError(file.string() + ": the '" + std::string(descriptor_symbol) +
                          "' symbol does not return a delaylab plugin descriptor");
  if (d->abi_version != plugin_abi_version)
    throw AbiMismatchError(file.string() + ": built for plugin ABI version " + std::to_string(d->abi_version) +
                           ", this delaylab needs version " + std::to_string(plugin_abi_version) +
                           "; rebuild the plugin against this delaylab");
  if (d->descriptor_size != sizeof(PluginDescriptor))
    throw AbiMismatchError(file.string() + ": plugin descriptor of " + std::to_string(d->descriptor_size) +
                           " bytes, this delaylab expects " + std::to_string(sizeof(PluginDescriptor)) +
                           "; rebuild the plugin against this delaylab");
  const char* fp = d->build_fingerprint ? d->build_fingerprint : "";
  if (std::strcmp(fp, DELAYLAB_BUILD_FINGERPRINT) != 0)
    throw AbiMismatchError(file.string() + ": build fingerprint mismatch: plugin '" + fp + "', delaylab '" +
                           DELAYLAB_BUILD_FINGERPRINT + "'; rebuild the plugin with the same compiler and libraries");
  if (d->kind < PluginKind::plant || d->kind > PluginKind::controller || !d->info.name || !d->parameters ||
      !d->create)
    throw PluginLoadError(file.string() + ": incomplete plugin descriptor");

  auto entry = std::make_unique<PluginEntry>();
  entry->kind = d->kind;
  entry->name = d->info.name;
  entry->version = d->info.version ? d->info.version : "";
  entry->summary = d->info.summary ? d->info.summary : "";
  entry->file = file;
  entry->descriptor = d;
  try {
    entry->params = d->parameters();
  } catch (...) {
    throw PluginLoadError(file.string() + ": parameters() threw: " + current_exception_text());
  }
  if (const std::string bad = declaration_problem(*entry); !bad.empty())
    throw PluginLoadError(file.string() + ": " + std::string(to_string(entry->kind)) + " '" + entry->name + "': " + bad +
                          "; fix the plugin's declarations and rebuild it");
  entry->library = std::move(loaded);
  return entry;
}

void PluginRegistry::add(std::unique_ptr<PluginEntry> entry) {
  for (const auto& other : entries_)
    if (other->name == entry->name)
      throw PluginLoadError("two plugins are named '" + entry->name + "': " + other->file.string() + " and " +
                            entry->file.string() + "; remove one from the plugin path");
  entries_.push_back(std::move(entry));
}

const PluginEntry* PluginRegistry::find_any(std::string_view name) const {
  for (const auto& e : entries_)
    if (e->name == name) return e.get();
  return nullptr;
}

std::vector<const PluginEntry*> PluginRegistry::of_kind(PluginKind kind) const {
  std::vector<const PluginEntry*> out;
  for (const auto& e : entries_)
    if (e->kind == kind) out.push_back(e.get());
  std::sort(out.begin(), out.end(), [](auto* a, auto* b) { return a->name < b->name; });
  return out;
}

const PluginEntry& PluginRegistry::find(PluginKind kind, std::string_view name) const {
  const PluginEntry* e = find_any(name);
  if (e && e->kind == kind) return *e;
  std::string msg = "unknown " + std::string(to_string(kind)) + " plugin '" + std::string(name) + "'";
  if (e) msg += " ('" + std::string(name) + "' is a " + std::string(to_string(e->kind)) + " plugin)";
  const auto names = of_kind(kind);
  if (names.empty()) {
    msg += "; no " + std::string(to_string(kind)) + " plugins are on the plugin path";
  } else {
    msg += "; available " + std::string(to_string(kind)) + " plugins: ";
    for (std::size_t i = 0; i < names.size(); ++i) msg += (i ? ", " : "") + names[i]->name;
  }
  throw UnknownPluginError(msg + where_searched());
}

std::string PluginRegistry::where_searched() const {
  std::string folders;
  for (const auto& p : searched_) folders += (folders.empty() ? "" : ", ") + p.string();
  return "; searched " + (folders.empty() ? std::string("no folder") : folders) +
         " (add a folder or library with DELAYLAB_PLUGIN_PATH=DIR[:DIR…] or --plugin-path DIR)";
}

PluginBase* PluginRegistry::construct(const PluginEntry& entry, const BuildContext& ctx) {
  return guard_plugin_call(std::string(to_string(entry.kind)) + " '" + entry.name + "'",
                           [&] { return entry.descriptor->create(ctx); });
}

}  // namespace delaylab
