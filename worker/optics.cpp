#include "gonio/worker/optics.h"

#include <cmath>

namespace gonio::worker {

Fresnel FresnelCoefficients(double n1, double n2, double cos_i) {
  Fresnel f;
  const double ci = cos_i;
  const double eta = n1 / n2;
  // Snell: cos^2(theta_t) = 1 - (n1/n2)^2 sin^2(theta_i). Below zero the transmitted wave is
  // evanescent; cos_t = +i q makes exp(i k n2 cos_t z) decay into medium 2 under the exp(+i k P)
  // convention the tracer uses, and gives the reflection phases of eqs. 3-4 (section 2.1).
  const double sin2_t = eta * eta * (1.0 - ci * ci);
  const double cos2_t = 1.0 - sin2_t;
  if (cos2_t >= 0.0) {
    f.cos_t = Complex(std::sqrt(cos2_t), 0.0);
  } else {
    f.cos_t = Complex(0.0, std::sqrt(-cos2_t));
    f.total_internal_reflection = true;
  }
  if (!f.total_internal_reflection) {
    // Real coefficients (the common case): real arithmetic, no complex division.
    // Two divisions and one square root besides cos_t's (every split of the tracer calls this).
    const double ct = f.cos_t.real();
    const double inv_s = 1.0 / (n1 * ci + n2 * ct), inv_p = 1.0 / (n2 * ci + n1 * ct);
    f.rs = (n1 * ci - n2 * ct) * inv_s;
    f.rp = (n2 * ci - n1 * ct) * inv_p;
    f.ts = 2.0 * n1 * ci * inv_s;
    f.tp = 2.0 * n1 * ci * inv_p;
    // t sqrt(n2 cos_t / (n1 cos_i)) = 2 sqrt(n1 cos_i n2 cos_t) / d.
    const double root = 2.0 * std::sqrt(n1 * ci * n2 * ct);
    f.ts_power = root * inv_s;
    f.tp_power = root * inv_p;
    return f;
  }
  const Complex ct = f.cos_t;
  const Complex ds = n1 * ci + n2 * ct;
  const Complex dp = n2 * ci + n1 * ct;
  f.rs = (n1 * ci - n2 * ct) / ds;
  f.rp = (n2 * ci - n1 * ct) / dp;
  f.ts = 2.0 * n1 * ci / ds;
  f.tp = 2.0 * n1 * ci / dp;
  if (f.total_internal_reflection) {
    // No power crosses the interface (the evanescent wave carries none on average).
    f.ts_power = f.tp_power = Complex(0.0, 0.0);
  } else {
    // |E|^2 proportional to power: transmitted power fraction is n2 cos_t |t|^2 / (n1 cos_i).
    const double scale = std::sqrt(n2 * ct.real() / (n1 * ci));
    f.ts_power = f.ts * scale;
    f.tp_power = f.tp * scale;
  }
  return f;
}

}  // namespace gonio::worker
