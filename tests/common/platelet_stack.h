// The closed form the platelet tests compare with (paper 4.2): the oblique reflectance of a
// coating / mica / coating stack, shared by tests/worker and tests/paints.
#ifndef GONIO_TESTS_COMMON_PLATELET_STACK_H_
#define GONIO_TESTS_COMMON_PLATELET_STACK_H_

#include <cmath>
#include <complex>

namespace gonio::testing {

// Reflectance of the coating (index nc, thickness dc_nm) / mica (nm, dm_nm) / coating stack in a
// medium of index n0, met at angle theta (rad) in it, for one polarization: characteristic
// matrices with the tilted admittances eta_s = n cos, eta_p = n / cos (Born and Wolf 1.6.2), at
// wavenumber sigma in 1/nm. In double: the phases are what the tests check.
inline double PlateletStackR(double n0, double theta, bool p_pol, double nc, double dc_nm,
                             double nm, double dm_nm, double sigma) {
  using C = std::complex<double>;
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double s0 = n0 * std::sin(theta);
  auto cosine = [&](double n) { return std::sqrt(1.0 - (s0 / n) * (s0 / n)); };
  auto eta = [&](double n) { return p_pol ? n / cosine(n) : n * cosine(n); };
  C m11 = 1, m12 = 0, m21 = 0, m22 = 1;
  const double ns[3] = {nc, nm, nc}, ds[3] = {dc_nm, dm_nm, dc_nm};
  for (int k = 0; k < 3; ++k) {
    const double delta = kTwoPi * ns[k] * ds[k] * cosine(ns[k]) * sigma, e = eta(ns[k]);
    const C a = std::cos(delta), b = C(0, std::sin(delta) / e), c = C(0, e * std::sin(delta));
    const C n11 = m11 * a + m12 * c, n12 = m11 * b + m12 * a;
    const C n21 = m21 * a + m22 * c, n22 = m21 * b + m22 * a;
    m11 = n11, m12 = n12, m21 = n21, m22 = n22;
  }
  const double e0 = eta(n0);
  const C num = e0 * m11 + e0 * e0 * m12 - m21 - e0 * m22;
  const C den = e0 * m11 + e0 * e0 * m12 + m21 + e0 * m22;
  return std::norm(num / den);
}

// PlateletStackR averaged over the wavenumbers [lo, hi] (1/nm), as the tracer averages a bin:
// composite Simpson on `steps` intervals (even).
inline double PlateletStackBinR(double n0, double theta, bool p_pol, double nc, double dc_nm,
                                double nm, double dm_nm, double lo, double hi, int steps = 2000) {
  double sum = 0;
  for (int k = 0; k <= steps; ++k) {
    const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
    sum += w * PlateletStackR(n0, theta, p_pol, nc, dc_nm, nm, dm_nm, lo + (hi - lo) * k / steps);
  }
  return sum / (3.0 * steps);
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_COMMON_PLATELET_STACK_H_
