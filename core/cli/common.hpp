// Shared steps of the subcommands: loading plugins and experiment documents.
#pragma once

#include "commands.hpp"

#include "config.hpp"
#include "loader.hpp"

namespace delaylab::cli {

PluginRegistry load_registry(const CommonOptions& common);
ExperimentDocument load_document(const RunOptions& opt);

}  // namespace delaylab::cli
