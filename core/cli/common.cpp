#include "common.hpp"

namespace delaylab::cli {

PluginRegistry load_registry(const CommonOptions& common) {
  return PluginRegistry::discover(PluginRegistry::search_path(common.plugin_path));
}

ExperimentDocument load_document(const RunOptions& opt) {
  ExperimentDocument doc = ExperimentDocument::parse_file(opt.file);
  for (const auto& s : opt.overrides) doc.set(s);
  return doc;
}

}  // namespace delaylab::cli
