#include "common.hpp"

#include <iostream>

namespace delaylab::cli {

PluginRegistry load_registry(const CommonOptions& common) {
  PluginRegistry reg = PluginRegistry::discover(PluginRegistry::search_path(common.plugin_path));
  for (const auto& w : reg.warnings()) std::cerr << "delaylab: warning: " << w << '\n';
  return reg;
}

ExperimentDocument load_document(const RunOptions& opt) {
  ExperimentDocument doc = ExperimentDocument::parse_file(opt.file);
  for (const auto& s : opt.overrides) doc.set(s);
  return doc;
}

}  // namespace delaylab::cli
