// Test helper: the microfacet BRDF and BTDF of Walter, Marschner, Li and Torrance, "Microfacet
// models for refraction through rough surfaces" (EGSR 2007), with the Beckmann distribution and
// its exact Smith shadowing, for a dielectric interface from index 1 (above) into n (below).
// A Gaussian surface of RMS height sigma and autocorrelation length l has alpha = 2 sigma / l
// (DESIGN.md). Directions point away from the surface; i above, o above (BRDF) or below (BTDF).
#ifndef GONIO_TESTS_STORAGE_WALTER_H_
#define GONIO_TESTS_STORAGE_WALTER_H_

#include <algorithm>
#include <cmath>

#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"

namespace gonio::testing {

// Unpolarised Fresnel reflectance from index 1 into n at incidence cosine c (Born and Wolf
// 1.5.3).
inline double WalterFresnel(double c, double n) {
  c = std::abs(c);
  const double s2 = std::max(0.0, 1.0 - c * c);
  const double ct = std::sqrt(std::max(0.0, 1.0 - s2 / (n * n)));
  const double rs = (c - n * ct) / (c + n * ct);
  const double rp = (n * c - ct) / (n * c + ct);
  return 0.5 * (rs * rs + rp * rp);
}

// Beckmann normal distribution, eq. 25: D(h) = exp(-tan^2 / a^2) / (pi a^2 cos^4).
inline double BeckmannD(double cos_h, double alpha) {
  if (cos_h <= 0) return 0.0;
  const double c2 = cos_h * cos_h, tan2 = (1.0 - c2) / c2;
  return std::exp(-tan2 / (alpha * alpha)) / (kPi * alpha * alpha * c2 * c2);
}

// Smith masking of the Beckmann distribution, eq. 27 (exact form), for v on either side:
// G1 = chi+((v.h)/(v.n)) 2 / (1 + erf(a) + exp(-a^2) / (a sqrt(pi))), a = 1 / (alpha tan).
inline double BeckmannG1(const Vec3& v, const Vec3& h, double alpha) {
  if (Dot(v, h) * v.z <= 0) return 0.0;
  const double c = std::abs(v.z), t = std::sqrt(std::max(0.0, 1.0 - c * c)) / c;
  if (t == 0) return 1.0;
  const double a = 1.0 / (alpha * t);
  return 2.0 / (1.0 + std::erf(a) + std::exp(-a * a) / (a * std::sqrt(kPi)));
}

// Eq. 20: f_r = F(i.h) G(i, o) D(h) / (4 |i.n| |o.n|), h the normalised i + o.
inline double WalterBrdf(const Vec3& i, const Vec3& o, double alpha, double n) {
  if (o.z <= 0 || i.z <= 0) return 0.0;
  const Vec3 h = Normalize(i + o);
  return WalterFresnel(Dot(i, h), n) * BeckmannG1(i, h, alpha) * BeckmannG1(o, h, alpha) *
         BeckmannD(h.z, alpha) / (4.0 * i.z * o.z);
}

// Eq. 21 with h_t = -(n_i i + n_o o) normalised (eq. 16), oriented up; n_i = 1, n_o = n:
//   f_t = |i.h| |o.h| / (|i.n| |o.n|) n^2 (1 - F(i.h)) G D / ((i.h) + n (o.h))^2.
// It integrates, with |cos theta_o|, to the transmitted fraction of the power.
inline double WalterBtdf(const Vec3& i, const Vec3& o, double alpha, double n) {
  if (i.z <= 0 || o.z >= 0) return 0.0;
  Vec3 h = Normalize(-(i + o * n));
  if (h.z < 0) h = -h;
  const double ih = Dot(i, h), oh = Dot(o, h);
  if (ih <= 0 || oh >= 0) return 0.0;
  const double denom = ih + n * oh;
  return std::abs(ih) * std::abs(oh) / (i.z * std::abs(o.z)) * n * n *
         (1.0 - WalterFresnel(ih, n)) * BeckmannG1(i, h, alpha) * BeckmannG1(o, h, alpha) *
         BeckmannD(h.z, alpha) / (denom * denom);
}

// Walter's BRDF averaged over a captured cell (a spherical polygon) as eq. 9 of the paper averages
// the capture, int_cell f cos dw / int_cell cos dw: the midpoint rule on the cell's fan triangles,
// each subdivided `levels` times (4^levels triangles).
inline void AccumulateWalter(const storage::Triangle& t, int levels, const Vec3& i, double alpha,
                             double n, double* fc, double* c) {
  if (levels == 0) {
    const Vec3 m = Normalize(t.a + t.b + t.c);
    if (m.z <= 0) return;
    const double w = storage::SolidAngle(t) * m.z;
    *fc += WalterBrdf(i, m, alpha, n) * w;
    *c += w;
    return;
  }
  for (const storage::Triangle& sub : storage::Subdivide(t)) {
    AccumulateWalter(sub, levels - 1, i, alpha, n, fc, c);
  }
}

inline double WalterCellAverage(const storage::SphericalPolygon& p, const Vec3& i, double alpha,
                                double n, int levels) {
  double fc = 0, c = 0;
  for (int k = 1; k + 1 < p.n; ++k) {
    AccumulateWalter({p.v[0], p.v[k], p.v[k + 1]}, levels, i, alpha, n, &fc, &c);
  }
  return c > 0 ? fc / c : 0.0;
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_STORAGE_WALTER_H_
