// Test helper: closed-form Fresnel reflectance of one interface and of a clear pane.
#ifndef GONIO_TESTS_STORAGE_FRESNEL_H_
#define GONIO_TESTS_STORAGE_FRESNEL_H_

#include <cmath>

namespace gonio::testing {

// Unpolarised Fresnel reflectance of one interface (n1 -> n2) at incidence theta (degrees),
// per polarisation.
inline void Fresnel(double n1, double n2, double theta_deg, double* rs, double* rp) {
  const double ci = std::cos(theta_deg * 3.14159265358979323846 / 180);
  const double si = std::sqrt(1 - ci * ci);
  const double st = n1 / n2 * si;
  if (st >= 1) {
    *rs = *rp = 1;
    return;
  }
  const double ct = std::sqrt(1 - st * st);
  const double s = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  const double p = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
  *rs = s * s;
  *rp = p * p;
}

// A non-absorbing pane in air with incoherent faces: per polarisation R1 + T1^2 R1 / (1 - R1^2)
// = 2 R1 / (1 + R1) (the reflections of both faces added in power), averaged over s and p.
inline double SlabReflectance(double n, double theta_deg) {
  double rs, rp;
  Fresnel(1.0, n, theta_deg, &rs, &rp);
  return 0.5 * (2 * rs / (1 + rs) + 2 * rp / (1 + rp));
}
inline double SlabTransmittance(double n, double theta_deg) {
  double rs, rp;
  Fresnel(1.0, n, theta_deg, &rs, &rp);
  return 0.5 * ((1 - rs) / (1 + rs) + (1 - rp) / (1 + rp));
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_STORAGE_FRESNEL_H_
