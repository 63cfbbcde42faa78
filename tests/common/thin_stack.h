// Closed forms of plane-parallel stacks for the tests (issue 25): reflectance and transmittance of
// films (lossless or absorbing) between two clear half-spaces, per polarization, by Rouard's
// recursion over the interfaces' Fresnel coefficients -- a different route from the tracer's
// characteristic matrices (worker/stack_optics.cpp), so the two check each other.
#ifndef GONIO_TESTS_COMMON_THIN_STACK_H_
#define GONIO_TESTS_COMMON_THIN_STACK_H_

#include <cmath>
#include <complex>
#include <vector>

namespace gonio::testing {

struct Film {
  double index;
  double thickness_nm;
  double k = 0.0;  // extinction coefficient: N = n + i k, fields ~ exp(i (k z - omega t))
};

struct StackRT {
  double rs = 0, rp = 0, ts = 0, tp = 0;
  double R() const { return 0.5 * (rs + rp); }  // natural light
  double T() const { return 0.5 * (ts + tp); }
};

// From the half-space n0 at angle theta0 (rad) through `films` (in the order met) into ne, at
// wavenumber sigma (1/nm). Beyond the exit's critical angle T = 0 (and R = 1). An absorbing exit
// (ke > 0, a metal: N = ne + i ke here) takes what it transmits: T is left 0, R is exact.
inline StackRT ThinStackRT(double n0, double ne, double theta0, const std::vector<Film>& films,
                           double sigma, double ke = 0.0) {
  using C = std::complex<double>;
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double inv = n0 * std::sin(theta0);  // Snell's invariant n sin
  std::vector<C> n{n0};
  for (const Film& f : films) n.push_back(C(f.index, f.k));
  n.push_back(C(ne, ke));
  std::vector<C> c(n.size());
  for (size_t j = 0; j < n.size(); ++j) {
    const C s = inv / n[j];
    c[j] = std::sqrt(1.0 - s * s);  // imaginary beyond a critical angle (Im >= 0: decaying)
  }
  StackRT out;
  for (int pol = 0; pol < 2; ++pol) {
    // Interface j between medium j and j + 1, field-amplitude coefficients.
    auto rt = [&](size_t j, C* r, C* t) {
      const C a = n[j] * c[j], b = n[j + 1] * c[j + 1];
      if (pol == 0) {
        *r = (a - b) / (a + b);
        *t = 2.0 * a / (a + b);
      } else {
        const C pa = n[j + 1] * c[j], pb = n[j] * c[j + 1];
        *r = (pa - pb) / (pa + pb);
        *t = 2.0 * n[j] * c[j] / (pa + pb);
      }
    };
    const size_t last = n.size() - 2;
    C r, t;
    rt(last, &r, &t);
    for (size_t j = last; j-- > 0;) {
      C rj, tj;
      rt(j, &rj, &tj);
      const C e = std::exp(C(0.0, kTwoPi * sigma * films[j].thickness_nm) * n[j + 1] * c[j + 1]);
      const C den = 1.0 + rj * r * e * e;
      t = tj * t * e / den;
      r = (rj + r * e * e) / den;
    }
    const double tir = std::abs(c.back().imag()) > 0.0 || ke > 0.0 ? 0.0 : 1.0;
    const double ratio = tir * (ne * c.back().real()) / (n0 * c.front().real());  // clear media
    (pol == 0 ? out.rs : out.rp) = std::norm(r);
    (pol == 0 ? out.ts : out.tp) = ratio * std::norm(t);
  }
  return out;
}

// Composite Simpson weights on `steps` (even) intervals of [lo, hi], for bin averages in sigma.
template <typename F>
double SimpsonMean(double lo, double hi, int steps, F f) {
  double sum = 0;
  for (int k = 0; k <= steps; ++k) {
    const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
    sum += w * f(lo + (hi - lo) * k / steps);
  }
  return sum / (3.0 * steps);
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_COMMON_THIN_STACK_H_
