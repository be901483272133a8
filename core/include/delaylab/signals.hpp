// What flows between plugins within one sample (the loop in <delaylab/engine.hpp>
// and docs/conventions.md): the predictor's output and the controller's input.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace delaylab {

// The plant's output at sample t (convention 5).
struct Measurement {
  double y;       // measured: y_true(t) + v(t)
  double y_true;  // without the measurement noise
};

// The predictor's output after the measurement update with y(t) (convention 4).
struct Prediction {
  // yhat[i] = ŷ(t+i|t), i = 0 … d: yhat[0] the filtered current output,
  // yhat[d] = ŷ(t+d|t) the delay-compensated one. Entries below the
  // predictor's first_horizon() are not provided (left NaN).
  std::span<const double> yhat;
  // Values of the predictor's extra_signals(), in the same order.
  std::span<const double> extra;

  double at(int i) const { return yhat[static_cast<std::size_t>(i)]; }
  double delay_compensated() const { return yhat.back(); }
};

// Everything the controller may read at sample t.
struct ControlInput {
  long t = 0;
  double y = 0.0;                    // measured y(t)
  std::span<const double> setpoint;  // y*(t), y*(t+1), …, y*(t+d+1)
  const Prediction* prediction = nullptr;
};

}  // namespace delaylab
