// Finding, checking and loading plugin libraries (Boost.DLL).
//
// Search path, in order: the plugin folder of the running executable's tree
// (the build's, or the install prefix's for an installed delaylab), then
// DELAYLAB_PLUGIN_PATH (':'-separated), then each --plugin-path. A folder
// contributes its *.so files; a path may also name one library.
// Refused, each with a message naming the file: a file that is not a loadable
// library, a library without the descriptor symbol (looked for in the file,
// before it is loaded and can run any code), an ABI or build fingerprint
// mismatch. A library named on the path that is refused is an error; one
// found in a folder is skipped with a warning, and so is anything there that
// is not a regular file (after symlinks: FIFOs, folders, dangling links,
// loops) and a path entry that does not exist. Two plugins of one name are
// an error (both files named).
#pragma once

#include <delaylab/plugin.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

class LoadedLibrary;  // a loaded shared library; lives while anything made from it does

struct PluginEntry {
  PluginKind kind;
  std::string name, version, summary;
  std::vector<ParamDecl> params;
  std::filesystem::path file;
  std::shared_ptr<const LoadedLibrary> library;
  const PluginDescriptor* descriptor = nullptr;

  const ParamDecl* param(std::string_view name) const;
};

// An instance of a plugin. Declared members keep the library loaded until the
// object made from it is gone (Boost.DLL's "library outlives what it made").
template <class Interface>
class Instance {
 public:
  Instance() = default;
  Instance(std::shared_ptr<const LoadedLibrary> lib, std::unique_ptr<Interface> obj, const PluginEntry* entry)
      : library_(std::move(lib)), object_(std::move(obj)), entry_(entry) {}
  Interface* operator->() const noexcept { return object_.get(); }
  Interface& operator*() const noexcept { return *object_; }
  Interface* get() const noexcept { return object_.get(); }
  const PluginEntry& entry() const noexcept { return *entry_; }

 private:
  std::shared_ptr<const LoadedLibrary> library_;  // destroyed last
  std::unique_ptr<Interface> object_;
  const PluginEntry* entry_ = nullptr;
};

class PluginRegistry {
 public:
  // The default search path followed by `extra` (from --plugin-path).
  static std::vector<std::filesystem::path> search_path(const std::vector<std::filesystem::path>& extra = {});
  // Loads every plugin on `path`; throws PluginLoadError / AbiMismatchError
  // for a library named on it, or two plugins of one name; what it skipped
  // is in warnings().
  static PluginRegistry discover(const std::vector<std::filesystem::path>& path);

  // Loads one library file; throws as above.
  void load_file(const std::filesystem::path& file);

  // What discover() skipped, one message a file or folder, each naming it.
  const std::vector<std::string>& warnings() const noexcept { return warnings_; }

  // Throws UnknownPluginError listing the plugins of that kind and where_searched().
  const PluginEntry& find(PluginKind kind, std::string_view name) const;
  const PluginEntry* find_any(std::string_view name) const;
  std::vector<const PluginEntry*> of_kind(PluginKind kind) const;
  const std::vector<std::unique_ptr<PluginEntry>>& entries() const noexcept { return entries_; }
  // For a message about a missing plugin: the folders and libraries
  // discover() searched, and how to add one.
  std::string where_searched() const;

  // Builds an instance; an exception from the plugin's constructor is copied
  // into a core-owned one (ParamError keeps its parameter name).
  template <class Interface>
  static Instance<Interface> create(const PluginEntry& entry, const BuildContext& ctx) {
    return Instance<Interface>(entry.library, std::unique_ptr<Interface>(static_cast<Interface*>(construct(entry, ctx))),
                               &entry);
  }

 private:
  static PluginBase* construct(const PluginEntry& entry, const BuildContext& ctx);
  // Checks and loads one library; throws PluginLoadError / AbiMismatchError.
  static std::unique_ptr<PluginEntry> read_plugin(const std::filesystem::path& file);
  // Adds a loaded plugin; throws PluginLoadError on a name clash.
  void add(std::unique_ptr<PluginEntry> entry);
  std::vector<std::unique_ptr<PluginEntry>> entries_;  // stable addresses
  std::vector<std::string> warnings_;
  std::vector<std::filesystem::path> searched_;
};

// What the exception being handled (call it in a catch block) says: its
// what(), a thrown C string or std::string, or, for anything else a plugin
// may throw (the ABI is C++: `throw 42;`), that it is not a std::exception.
std::string current_exception_text();

// Runs `f`, copying any exception thrown inside a plugin into a core-owned
// PluginError whose message starts with `where` (e.g. "predictor 'kfp'").
template <class F>
auto guard_plugin_call(const std::string& where, F&& f) -> decltype(f());

}  // namespace delaylab

#include <stdexcept>

template <class F>
auto delaylab::guard_plugin_call(const std::string& where, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const ParamError& e) {
    throw ParamError(e.param(), e.what());
  } catch (const std::exception& e) {
    throw PluginError(where + ": " + e.what());
  } catch (...) {
    throw PluginError(where + ": " + current_exception_text());
  }
}
