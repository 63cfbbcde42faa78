// A monotone piecewise cubic through (x_i, y_i) (Fritsch and Carlson, SIAM J. Numer. Anal. 17,
// 238 (1980), with the weighted harmonic-mean slopes of Fritsch and Butland as scipy's
// PchipInterpolator takes them), written here from the definition for the query tests to
// compare the query's own interpolation of albedos in theta against.
#ifndef GONIO_TESTS_STORAGE_MONOTONE_CUBIC_H_
#define GONIO_TESTS_STORAGE_MONOTONE_CUBIC_H_

#include <cmath>
#include <cstddef>
#include <vector>

namespace gonio::testing {

// The interpolant at x (x within [x.front(), x.back()], x sorted and distinct, at least 2 points).
inline double MonotoneCubic(const std::vector<double>& xs, const std::vector<double>& ys,
                            double x) {
  const size_t n = xs.size();
  std::vector<double> h(n - 1), s(n - 1), m(n, 0.0);
  for (size_t i = 0; i + 1 < n; ++i) {
    h[i] = xs[i + 1] - xs[i];
    s[i] = (ys[i + 1] - ys[i]) / h[i];
  }
  if (n == 2) {
    m[0] = m[1] = s[0];
  } else {
    for (size_t i = 1; i + 1 < n; ++i) {
      if (s[i - 1] * s[i] > 0) {
        const double a = 2 * h[i] + h[i - 1], b = h[i] + 2 * h[i - 1];
        m[i] = (a + b) / (a / s[i - 1] + b / s[i]);
      }
    }
    // Ends: the three-point (non-centred) estimate, kept monotone.
    auto end = [](double h0, double h1, double s0, double s1) {
      const double d = ((2 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
      if (std::signbit(d) != std::signbit(s0) || d == 0) return 0.0;
      if (std::signbit(s0) != std::signbit(s1) && std::abs(d) > 3 * std::abs(s0)) return 3 * s0;
      return d;
    };
    m[0] = end(h[0], h[1], s[0], s[1]);
    m[n - 1] = end(h[n - 2], h[n - 3], s[n - 2], s[n - 3]);
  }
  size_t i = 0;
  while (i + 2 < n && x > xs[i + 1]) ++i;
  const double t = (x - xs[i]) / h[i];
  return ys[i] * (1 + 2 * t) * (1 - t) * (1 - t) + h[i] * m[i] * t * (1 - t) * (1 - t) +
         ys[i + 1] * t * t * (3 - 2 * t) + h[i] * m[i + 1] * t * t * (t - 1);
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_STORAGE_MONOTONE_CUBIC_H_
