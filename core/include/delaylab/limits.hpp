// The longest horizon, delay and model order delaylab simulates. Plugins
// declare the ranges of their parameters with them (`at`, `delay`, the
// length of `a`), and the host checks the experiment's horizon and the
// design model against them before it allocates anything for a run.
#pragma once

#include <cstdint>

namespace delaylab {

// T, the horizon: a run keeps its whole trace in memory (seven columns of
// doubles, and the predictor's extra signals), 560 MB for each worker
// thread at 10^7 samples; a longer study is a grid of shorter runs.
inline constexpr std::int64_t max_samples = 10'000'000;

// d, in samples: the augmented state space has n + d states (Eqs. 6-7) and a
// Kalman predictor's Riccati solution (n + d)² numbers, found in O((n + d)³)
// per iteration: the steady-state KFP takes 80 s to build at d = 1000.
inline constexpr std::int64_t max_delay = 1000;

// n, the order of A(q⁻¹): the same state space and Riccati solution; the
// paper's processes are of order 1 and 2.
inline constexpr std::int64_t max_order = 100;

}  // namespace delaylab
