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

// d, in samples: the augmented state space has n + d states (Eqs. 6-7), and
// what is solved on it grows as (n + d)³: the exact analysis of a loop (an
// eigenvalue problem of about 2(n + d) states) takes 0.8 s at d = 100 and 19 s
// at d = 300 (a steady-state KFP's Riccati solution 2.4 s more), and would
// take about 12 minutes a cell at d = 1000.
inline constexpr std::int64_t max_delay = 300;

// n, the order of A(q⁻¹): the same state space and Riccati solution; the
// paper's processes are of order 1 and 2.
inline constexpr std::int64_t max_order = 100;

// N, the states of the closed loop the exact analysis solves on (every
// plugin's linear realization, u(t−1), the d predictions held, and the extra
// delay of the delay-margin search): its matrices grow as N² and its
// eigenvalue and Lyapunov problems as N³ (3000 states: 22 s and 0.67 GB for
// one cell). The paper's largest loops (n = 100, d = 300, a KFP) stay below
// it. A loop beyond it is not analysed, only simulated, and says so; this
// is checked from the realizations' sizes before anything is allocated for
// the analysis. To analyse larger loops, raise it here and rebuild.
inline constexpr std::int64_t max_analysis_states = 2000;

}  // namespace delaylab
