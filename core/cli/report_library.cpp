#include "report_library.hpp"

#include <delaylab/errors.hpp>

#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <string>

namespace delaylab::cli {

const reports::ReportFunctions& report_library() {
  static const reports::ReportFunctions* functions = nullptr;
  static std::once_flag once;
  std::call_once(once, [] {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) throw Error("cannot find the report library: the running program's location is unknown");
    const std::filesystem::path file = exe.parent_path() / DELAYLAB_BIN_TO_LIB / DELAYLAB_REPORT_LIBRARY;
    void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) throw Error("cannot load the report library " + file.string() + ": " + ::dlerror());
    using Get = const reports::ReportFunctions* (*)();
    const auto get = reinterpret_cast<Get>(::dlsym(handle, "delaylab_report_functions"));
    if (get == nullptr) throw Error(file.string() + ": no 'delaylab_report_functions' symbol; reinstall delaylab");
    functions = get();
  });
  return *functions;
}

}  // namespace delaylab::cli
