// Sizes counted in checked arithmetic, and the limits the host puts on what
// a user asks for, checked before anything of that size is allocated.
// (The horizon, delay and model order are in <delaylab/limits.hpp>, which
// plugins see too.)
//
//   experiment.replicates   1 … 10^9        a grid's runs are also bounded by --max-runs
//   --jobs                  0 … 256         0: every core
//   an experiment file      a regular file of text, at most 1 MB
//   frequency_response      points 2 … 100 000
//   memory                  a run's estimated footprint (setpoints, results,
//                           worker traces, kept traces) within the machine's
//                           physical memory
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace delaylab {

inline constexpr std::int64_t max_replicates = 1'000'000'000;
inline constexpr unsigned max_jobs = 256;
inline constexpr std::uint64_t max_experiment_file_bytes = 1'000'000;
inline constexpr std::int64_t max_plot_points = 100'000;

// a × b and a + b, or nullopt when the result does not fit.
std::optional<std::uint64_t> checked_mul(std::optional<std::uint64_t> a, std::optional<std::uint64_t> b);
std::optional<std::uint64_t> checked_add(std::optional<std::uint64_t> a, std::optional<std::uint64_t> b);

// The machine's physical memory in bytes; 0 when it cannot be told.
std::uint64_t physical_memory_bytes();

// "5.5 GB", "640 MB", "12 kB"; "more than 2^64 bytes" for nullopt.
std::string format_bytes(std::optional<std::uint64_t> bytes);

}  // namespace delaylab
