// A well-formed disturbance whose parameters() throws: the loader must turn the
// plugin's exception into its own PluginLoadError naming the file, and copy
// the message while the library is still loaded.
#include <delaylab/plugin.hpp>

#include <algorithm>

#include <stdexcept>

namespace {
using namespace delaylab;

class ThrowingParameters final : public Disturbance {
 public:
  static constexpr PluginInfo info{"throwing_parameters", "0.0.1", "test plugin: parameters() throws"};
  static std::vector<ParamDecl> parameters() {
    throw std::runtime_error("itest: parameters() refuses to declare anything");
  }
  explicit ThrowingParameters(const BuildContext&) {}

 protected:
  void do_values(long, std::span<double> out) override { std::fill(out.begin(), out.end(), 0.0); }
};
}  // namespace

DELAYLAB_PLUGIN(ThrowingParameters)
