// Command-line options that more than one command or binary declares:
// defined once, with their checks, so that `delaylab run` and
// `delaylab-mpi run` refuse the same input with the same message (exit 2).
#pragma once

#include "commands.hpp"

#include <CLI/CLI.hpp>

#include <string>

namespace delaylab::cli {

// An integer option in [lo, hi], checked on the text as given: CLI11 reads an
// out-of-range number as the nearest one it can hold (2^63 as 2^63 − 1).
CLI::Validator whole_number(long lo, long hi);

// --plugin-path, which every command takes.
void add_plugin_path_option(CLI::App& command, CommonOptions& common);

// The `run` subcommand and all its options (the experiment, --out, --set,
// --jobs, --quiet, --reduced, --max-runs, --resume, --shard, --junit, --plugin-path).
// `jobs_help` says what --jobs counts where the binaries differ.
// --lanes on|off into run.lanes
void add_lanes_option(CLI::App& command, RunOptions& run);

CLI::App* add_run_command(CLI::App& app, const std::string& description, const std::string& jobs_help,
                          RunOptions& run, CommonOptions& common);

}  // namespace delaylab::cli
