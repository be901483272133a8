// The fused program of issue 29's whole-process target: W1 hand-fused
// (w1_fused.hpp) as a process of its own, writing each cell's mean metrics
// as CSV to the file given (or stdout). `delaylab run` on W1 is measured
// against this process as a whole (README, "Performance").
//
//   build/bin/w1_fused OUT.csv
#include "w1_fused.hpp"

#include <cstdio>

int main(int argc, char** argv) {
  using namespace delaylab;
  // one argument at most, a file: `--help` or a typo is not written to
  if (argc > 2 || (argc == 2 && argv[1][0] == '-')) {
    std::fprintf(stderr, "usage: %s [OUT.csv]  (W1 hand-fused: each cell's mean metrics as CSV, to stdout without a file)\n",
                 argv[0]);
    return 2;
  }
  const auto cells = w1::cells();
  const auto means = w1::run_all();
  std::FILE* out = argc > 1 ? std::fopen(argv[1], "w") : stdout;
  if (!out) {
    std::perror(argv[1]);
    return 2;
  }
  std::fprintf(out, "cell,predictor,knob,var_e,var_e_true,var_u,var_du,var_pred\n");
  const char* names[] = {"KFP", "KFP-ss", "SP"};
  for (std::size_t c = 0; c < cells.size(); ++c)
    std::fprintf(out, "%zu,%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", c, names[int(cells[c].kind)], cells[c].knob,
                 means[c].var_e, means[c].var_e_true, means[c].var_u, means[c].var_du, means[c].var_pred);
  return out == stdout || std::fclose(out) == 0 ? 0 : 1;
}
