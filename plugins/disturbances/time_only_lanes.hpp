// The lanes (<delaylab/lanes.hpp>) of a disturbance that depends on t alone,
// with no stream and no state (ramp, sine, step): every lane has its one
// value at t, computed once by the same function as its scalar runs.
#pragma once

#include <delaylab/lanes.hpp>
#include <delaylab/plugin.hpp>

#include <cstddef>
#include <span>

namespace delaylab::disturbances {

// Signal: a copyable `double operator()(long t) const`, ξ(t).
template <class Signal>
class TimeOnlyLanes final : public DisturbanceLanes {
 public:
  explicit TimeOnlyLanes(const Signal& signal) : signal_(signal) {}
  void restart(std::span<const RandomStream, lane_width>) override {}
  void values(long t0, std::span<double> out) override {
    for (std::size_t i = 0; i < out.size(); i += lane_width)
      LaneDouble(signal_(t0 + static_cast<long>(i / lane_width))).store(out.data() + i);
  }

 private:
  Signal signal_;
};

}  // namespace delaylab::disturbances
