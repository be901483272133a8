// Errors a user can cause. Each carries a message that names the thing, the
// bad value and what would be valid; the CLI prints it and exits non-zero.
#pragma once

#include <delaylab/version.hpp>

#include <stdexcept>
#include <string>

namespace delaylab {

// Base of every user-facing error.
class DELAYLAB_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  ~Error() override;  // key function in the api library: one type info for host and plugins
};

// A bad experiment file, --set override or parameter value.
class DELAYLAB_API ConfigError : public Error {
 public:
  using Error::Error;
};

// Thrown by a plugin's constructor when a parameter value (or a combination)
// is unusable; the host adds the file and line of the parameter.
class DELAYLAB_API ParamError : public Error {
 public:
  ParamError(std::string param, const std::string& message)
      : Error(message), param_(std::move(param)) {}
  const std::string& param() const noexcept { return param_; }

 private:
  std::string param_;
};

// A plugin name that no loaded library declares.
class DELAYLAB_API UnknownPluginError : public Error {
 public:
  using Error::Error;
};

// A library that cannot be used as a plugin (not loadable, no descriptor,
// duplicate name).
class DELAYLAB_API PluginLoadError : public Error {
 public:
  using Error::Error;
};

// A plugin built against another ABI version or with another toolchain.
class DELAYLAB_API AbiMismatchError : public PluginLoadError {
 public:
  using PluginLoadError::PluginLoadError;
};

// An exception that escaped a plugin, copied into a core-owned object while
// the plugin's library was still loaded.
class DELAYLAB_API PluginError : public Error {
 public:
  using Error::Error;
};

}  // namespace delaylab
