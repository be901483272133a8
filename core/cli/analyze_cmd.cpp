// `delaylab analyze`: filled in with the Kalman module.
#include "common.hpp"

namespace delaylab::cli {

int command_analyze(const RunOptions& opt, bool, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const Experiment e = load_document(opt).resolve(reg);
  throw Error("analyze: predictor '" + e.predictor.entry->name + "' analysis is not built yet");
}

}  // namespace delaylab::cli
