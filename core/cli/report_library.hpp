// The report library (reports/assembly: plots and index.html), loaded the
// first time a command needs it (run, validate, suite), not at start-up:
// with OpenCV, FreeType and HarfBuzz it is 25 of the 36 libraries the CLI
// would otherwise load, and three quarters of its start-up time, which
// --version, plugins, describe and analyze never need.
#pragma once

#include "report.hpp"

namespace delaylab::cli {

// The library of this delaylab's own tree (<bin>/../<lib>), loaded once and
// never unloaded (exceptions and strings it made may live until exit).
// Throws delaylab::Error naming the file when it cannot be loaded.
const reports::ReportFunctions& report_library();

}  // namespace delaylab::cli
