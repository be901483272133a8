// The discrete Lyapunov equation lives in the plugin API, which plugins use
// too (a disturbance's stationary start): <delaylab/lyapunov.hpp>.
#pragma once

#include <delaylab/lyapunov.hpp>
