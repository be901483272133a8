// Times in seconds. When the plant gives its sample time Ts (a sampled
// continuous model: fopdt, sopdt, ipdt, tf), a time the experiment file
// gives in samples may be given in seconds instead:
//
//   [experiment] horizon_s = 600.0             for samples
//   [setpoint]   steps = [{ at_s = 30.0, value = 1.0 }]
//   [metrics]    start_s, end_s, offset_s      for start, end, offset_samples
//   a plugin's parameter X declared in samples:  X_s   (a disturbance's at_s, the PID's ti_s, …)
//                                      per sample: X_per_s (a ramp's slope_per_s: its rise per second)
//
// in the file, in --set and in grid axes ("disturbance[0].at_s" = [30.0, 60.0]).
// Samples stay the unit underneath: before an experiment is resolved, each
// such key is replaced by its parameter in samples (X = X_s / Ts, or
// X_per_s · Ts), and an error about it points at the key as written. A
// parameter that is an integer (a sample index, a count) must be a whole
// number of samples, within 10⁻⁹ of one: otherwise the key is refused,
// naming the value, Ts and the nearest valid times. Giving X and X_s both,
// or a time in seconds for a plant without a sample time, is refused.
#pragma once

#include "document.hpp"

#include <optional>
#include <vector>

namespace delaylab {

// The host's own keys in seconds, one list for the conversion and the
// experiment-file reference (a plugin's follow from its declarations,
// seconds_key_of). Each stands for an integer key in samples of `section`
// ("setpoint.steps": every step of the list).
struct HostTimeKey {
  const char* section;      // "experiment", "metrics", "setpoint.steps"
  const char* seconds_key;  // "horizon_s"
  const char* key;          // "samples"
};
const std::vector<HostTimeKey>& host_time_keys();

// The key in seconds a parameter may be given by ("ti_s" for ti, declared in
// samples; "slope_per_s" for a slope per sample), or "" when it has none.
std::string seconds_key_of(const ParamDecl& d);

// The document with its times in seconds converted, or nullopt when it has none.
std::optional<ExperimentDocument::Impl> with_times_in_samples(const ExperimentDocument::Impl& doc,
                                                             const PluginRegistry& registry);

}  // namespace delaylab
