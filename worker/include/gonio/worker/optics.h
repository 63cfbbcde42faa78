// The optics model of the paper's section 2: complex Fresnel amplitude coefficients.
#ifndef GONIO_WORKER_OPTICS_H_
#define GONIO_WORKER_OPTICS_H_

#include <complex>

namespace gonio::worker {

using Complex = std::complex<double>;

// Amplitude coefficients at an interface from index n1 into n2 for cos(theta_i) = cos_i in
// (0, 1]. Basis convention: s = unit(d x n) is shared by the incident, reflected and transmitted
// waves, and each wave's p = s x d, d its propagation direction. Then
//   r_s = (n1 ci - n2 ct) / (n1 ci + n2 ct),  t_s = 2 n1 ci / (n1 ci + n2 ct),
//   r_p = (n2 ci - n1 ct) / (n2 ci + n1 ct),  t_p = 2 n1 ci / (n2 ci + n1 ct),
// with ct complex: beyond the critical angle ct = i sqrt((n1/n2)^2 sin^2 - 1), which gives
// |r| = 1 and the phase jumps of eqs. 3-4. `ts_power`/`tp_power` are t times
// sqrt(n2 ct / n1 ci) (DESIGN.md), so |r|^2 + |t_power|^2 = 1; zero under TIR.
struct Fresnel {
  Complex rs, rp, ts, tp;
  Complex ts_power, tp_power;
  Complex cos_t;
  bool total_internal_reflection = false;
};
Fresnel FresnelCoefficients(double n1, double n2, double cos_i);

}  // namespace gonio::worker

#endif  // GONIO_WORKER_OPTICS_H_
