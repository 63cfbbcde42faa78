// The analytic BRDF `gonio fit` fits: the rough dielectric reflection of Walter, Marschner, Li
// and Torrance, "Microfacet models for refraction through rough surfaces" (EGSR 2007), plus a
// Lambertian diffuse term per wavelength bin:
//
//   f(i, o) = F(i.h, eta) G1(i) G1(o) D(h) / (4 |i.n| |o.n|) + rho_b / pi,   h = (i + o) / |i + o|
//
// (eq. 20 with the Smith G of eq. 23). Directions are unit vectors in the surface frame pointing
// away from the surface (DESIGN.md), i and o both above it (z > 0). eta is the index below the
// interface relative to the medium above it.
//
// The functions are templates in the parameters (alpha, eta) only, so the fit differentiates them
// with Ceres' dual numbers (ceres::Jet) while the directions stay plain doubles; T = double gives
// the values.
#ifndef GONIO_FIT_MICROFACET_H_
#define GONIO_FIT_MICROFACET_H_

#include <cmath>
#include <string>

#include "absl/status/statusor.h"
#include "gonio/storage/vec3.h"

namespace gonio::fit {

// The normal distribution D and its Smith masking G1.
enum class Distribution {
  kBeckmann,  // Walter et al. eq. 25 (D) and 27 (G1, the exact erf form)
  kGgx,       // Walter et al. eq. 33 (D) and 34 (G1)
};

// "beckmann" or "ggx"; INVALID_ARGUMENT naming the known models otherwise.
absl::StatusOr<Distribution> ParseDistribution(const std::string& name);
std::string DistributionName(Distribution d);

// Unpolarised Fresnel reflectance of a dielectric interface of relative index eta (> 1) at
// incidence cosine c = |i.h| (Walter et al. eq. 22, equal to the mean of Born and Wolf's
// |r_s|^2 and |r_p|^2):
//   g = sqrt(eta^2 - 1 + c^2),  F = (g - c)^2 / (2 (g + c)^2) (1 + ((c (g + c) - 1) / (c (g - c) +
//   1))^2).
template <typename T>
T DielectricFresnel(double c, const T& eta) {
  using std::sqrt;
  c = std::abs(c);
  const T g = sqrt(eta * eta - 1.0 + c * c);
  const T a = (g - c) / (g + c);
  const T b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
  return 0.5 * a * a * (1.0 + b * b);
}

// D(h) per unit solid angle of the microfacet normal, h.z = cos theta_h; zero below the surface.
//   Beckmann: exp(-tan^2 / alpha^2) / (pi alpha^2 cos^4)
//   GGX:      alpha^2 / (pi cos^4 (alpha^2 + tan^2)^2)
template <typename T>
T NormalDistribution(Distribution d, double cos_h, const T& alpha) {
  using std::exp;
  if (cos_h <= 0) return T(0.0);
  const double c2 = cos_h * cos_h, c4 = c2 * c2, tan2 = (1.0 - c2) / c2;
  const T a2 = alpha * alpha;
  if (d == Distribution::kBeckmann) return exp(-tan2 / a2) / (kPi * a2 * c4);
  const T s = a2 + tan2;
  return a2 / (kPi * c4 * s * s);
}

// Smith's masking of direction v by microfacets of normal h (chi+ of (v.h)/(v.n) included):
//   Beckmann: 2 / (1 + erf(a) + exp(-a^2) / (a sqrt(pi))),  a = 1 / (alpha tan theta_v)
//   GGX:      2 / (1 + sqrt(1 + alpha^2 tan^2 theta_v))
template <typename T>
T SmithG1(Distribution d, const Vec3& v, const Vec3& h, const T& alpha) {
  using std::erf;
  using std::exp;
  using std::sqrt;
  if (Dot(v, h) * v.z <= 0) return T(0.0);
  const double c = std::abs(v.z);
  const double tan = std::sqrt(std::max(0.0, 1.0 - c * c)) / c;
  if (tan == 0) return T(1.0);
  if (d == Distribution::kBeckmann) {
    const T a = 1.0 / (alpha * tan);
    return 2.0 / (1.0 + erf(a) + exp(-a * a) / (a * std::sqrt(kPi)));
  }
  return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * (tan * tan)));
}

// The specular lobe of eq. 20 (no diffuse term), in 1/sr; zero unless both i and o are above.
template <typename T>
T SpecularBrdf(Distribution d, const Vec3& i, const Vec3& o, const T& alpha, const T& eta) {
  if (i.z <= 0 || o.z <= 0) return T(0.0);
  const Vec3 h = Normalize(i + o);
  return DielectricFresnel(Dot(i, h), eta) * SmithG1(d, i, h, alpha) * SmithG1(d, o, h, alpha) *
         NormalDistribution(d, h.z, alpha) / (4.0 * i.z * o.z);
}

// The directional albedo of the specular lobe, the integral of SpecularBrdf(i, o) o.z over the
// outgoing hemisphere. Computed over the microfacet normals, where the integrand is smooth at
// every alpha: with dw_o = 4 |o.h| dw_h (Walter eq. 14) it is
//   E_h[ F G1(i) G1(o) |i.h| / (|i.n| h.n) ]  for h drawn from D(h) (h.n) dw_h,
// o = 2 (i.h) h - i, evaluated on a midpoint grid over the two uniform numbers of D's sampling
// inversion (Walter eqs. 28-29 for Beckmann, 35-36 for GGX): `n_theta` x `n_phi` points.
double SpecularAlbedo(Distribution d, const Vec3& i, double alpha, double eta, int n_theta = 256,
                      int n_phi = 128);

}  // namespace gonio::fit

#endif  // GONIO_FIT_MICROFACET_H_
