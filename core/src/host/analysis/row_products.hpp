// Small matrix-vector products of the analysis's time-domain sums (the
// deterministic response, the noises' impulse response), on row-major
// copies: the matrices are small (N ≈ 15) and Eigen's general products cost
// more in their set-up than in their sums.
#pragma once

#include <cstddef>

namespace delaylab {

// acc[o·acc_stride] += Σ_{c < cols} a[o·cols + c] · v[c·v_stride] for o < rows.
// Each row's sum is taken term by term in the order of c, as a plain loop
// takes it, so the bits are a plain loop's; four rows are summed side by side,
// four independent chains of additions instead of one, which is what makes it
// faster (a single sum waits on each addition before the next).
inline void accumulate_row_products(const double* a, int rows, int cols, const double* v, std::ptrdiff_t v_stride,
                                    double* acc, std::ptrdiff_t acc_stride) {
  int o = 0;
  for (; o + 4 <= rows; o += 4) {
    const double* a0 = a + static_cast<std::ptrdiff_t>(o) * cols;
    const double *a1 = a0 + cols, *a2 = a1 + cols, *a3 = a2 + cols;
    double s0 = acc[o * acc_stride], s1 = acc[(o + 1) * acc_stride], s2 = acc[(o + 2) * acc_stride],
           s3 = acc[(o + 3) * acc_stride];
    for (int c = 0; c < cols; ++c) {
      const double x = v[c * v_stride];
      s0 += a0[c] * x;
      s1 += a1[c] * x;
      s2 += a2[c] * x;
      s3 += a3[c] * x;
    }
    acc[o * acc_stride] = s0;
    acc[(o + 1) * acc_stride] = s1;
    acc[(o + 2) * acc_stride] = s2;
    acc[(o + 3) * acc_stride] = s3;
  }
  for (; o < rows; ++o) {
    const double* ao = a + static_cast<std::ptrdiff_t>(o) * cols;
    double s = acc[o * acc_stride];
    for (int c = 0; c < cols; ++c) s += ao[c] * v[c * v_stride];
    acc[o * acc_stride] = s;
  }
}

}  // namespace delaylab
