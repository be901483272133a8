// The parsed form of an experiment file (config.cpp and grid.cpp share it).
#pragma once

#include "config.hpp"

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

namespace delaylab {

struct ExperimentDocument::Impl {
  toml::table root;
  std::filesystem::path file;
  std::string display;                            // file name in messages
  std::shared_ptr<const std::string> text;        // as written (shared by the documents of a grid's cells)
  std::map<std::string, std::string> overrides;   // path -> "--set path=value"
  // The file as parsed: toml++ drops a node's source position when it is
  // copied (as a grid cell's document copies it), so positions come from here.
  std::shared_ptr<const toml::table> original;
};

// "file:line:column" of a node, or the --set / grid origin recorded for `path`.
std::string origin_of(const ExperimentDocument::Impl& doc, const std::string& path, const toml::node* n);
std::optional<ParamValue> toml_to_value(const toml::node& n);
// The integer a node holds: an integer, or a float that is a whole number
// (3.0) within ±9e15; none for anything else (and for no node).
std::optional<std::int64_t> whole_number(const toml::node* node);
// Any TOML node as JSON (tables, arrays and values), for [[plot]] and [[expect]].
nlohmann::json toml_to_json(const toml::node& n);
// The sample time in seconds the document's plant gives (0: none), from an
// instance of it; throws ConfigError as resolution does for a bad [plant].
double plant_sample_time(const ExperimentDocument::Impl& doc, const PluginRegistry& registry);

}  // namespace delaylab
