// The layout of a time-response report figure, shared by the plot benchmark
// and the sample PNGs of the plot tests: output, control signal, and the
// prediction error on a log axis, sharing the time axis. Series are added by
// the caller to subplots[0], [1], [2].
#pragma once

#include <delaylab/reports/plot.hpp>

#include <string>

namespace delaylab::test {

inline reports::Figure response_layout(const std::string& name, const std::string& title) {
  reports::Figure fig;
  fig.name = name;
  fig.title = title;
  fig.share_x = true;
  fig.subplots.resize(3);
  reports::Axes& y = fig.subplots[0];
  y.title = "Process output";
  y.y_label = "y [m]";
  reports::Axes& u = fig.subplots[1];
  u.title = "Control signal";
  u.y_label = "u [V]";
  reports::Axes& e = fig.subplots[2];
  e.title = "Prediction error";
  e.y_label = "|y − ŷ| [m]";
  e.x_label = "time [s]";
  e.log_y = true;
  return fig;
}

}  // namespace delaylab::test
