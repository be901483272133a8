// A plugin without lanes of its own, run in lanes (<delaylab/lanes.hpp>):
// lane_width instances of it, one after the other, each restarted with its
// lane's stream, with the numbers of its runs alone. Made here, out of sight
// of the lanes' loop (lanes.cpp): there GCC 12, seeing these classes, tested
// at every call whether the lane object was one of them, five tests a
// sample, and spilled registers around the tests.
#pragma once

#include "config.hpp"  // PluginSpec
#include "loader.hpp"  // PluginRegistry, Instance

#include <delaylab/lanes.hpp>
#include <delaylab/plugin.hpp>

#include <cstddef>
#include <memory>
#include <utility>

namespace delaylab {

// The lane object type of a plugin interface: what Interface::lanes() gives.
template <class Interface>
using LanesOf = typename decltype(std::declval<const Interface&>().lanes())::element_type;

// lane_width instances of the plugin of `spec`, built as the grid builds it
// (model: the design model, for a predictor or controller; samples: the
// run's length), made as the first restart() asks. A controller's lanes
// carry `predictions` (d + 1) ŷ and `extras` extra signals a lane.
template <class Interface>
std::unique_ptr<LanesOf<Interface>> scalar_lanes(const PluginSpec& spec, const ArxModel* model,
                                                                long samples, std::size_t predictions = 0,
                                                                std::size_t extras = 0);

}  // namespace delaylab
