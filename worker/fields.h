// Small value types shared by the tracer's files: complex field vectors, the per-ray random
// stream, spectra sampled at bin centres. Private to gonio_worker.
#ifndef GONIO_WORKER_FIELDS_H_
#define GONIO_WORKER_FIELDS_H_

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>

#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/optics.h"

namespace gonio::worker {

// A complex Cartesian 3-vector. Fields are kept in the fixed lab frame rather than as 2-vectors
// in a transverse basis carried with the ray: the two are equivalent (E . d = 0 holds), but the
// lab frame needs no basis transport, re-expressing a field in the s/p basis of an interface is
// two dot products, and parallel exits are summed in one common basis for free.
struct CVec3 {
  Complex x, y, z;
};
inline CVec3 operator+(const CVec3& a, const CVec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline CVec3 operator*(const CVec3& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline CVec3 operator*(const CVec3& a, Complex s) { return {a.x * s, a.y * s, a.z * s}; }
inline CVec3 Scaled(const Vec3& v, Complex c) { return {v.x * c, v.y * c, v.z * c}; }
inline Complex Project(const CVec3& e, const Vec3& u) { return e.x * u.x + e.y * u.y + e.z * u.z; }
inline Complex Hermitian(const CVec3& a, const CVec3& b) {  // a . conj(b)
  return a.x * std::conj(b.x) + a.y * std::conj(b.y) + a.z * std::conj(b.z);
}
inline double Norm2(const CVec3& a) { return std::norm(a.x) + std::norm(a.y) + std::norm(a.z); }

// SplitMix64 (Steele, Lea and Flood 2014): one 64-bit word of state seeded per ray, so seeding
// a million rays costs nothing (std::mt19937 carries 2.5 KB of state), and our own conversion
// to doubles keeps the stream identical across standard libraries (std distributions are not).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  // Standard normal (Box-Muller; one of the pair is dropped, which keeps the stream stateless).
  double Gaussian() {
    const double u1 = 1.0 - Uniform(), u2 = Uniform();  // u1 in (0, 1]
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  uint64_t state_;
};

// Mixes a seed with a stream label, so different consumers of one seed draw unrelated numbers.
inline uint64_t MixSeed(uint64_t seed, uint64_t label) {
  Rng r(seed ^ (label * 0xd1b54a32d192ed03ULL));
  return r.Next();
}

// Linear interpolation, constant beyond the ends (material.proto); `fallback` when empty.
inline double SpectrumAt(const proto::Spectrum& s, double nm, double fallback) {
  const int n = std::min(s.wavelength_nm_size(), s.value_size());
  if (n == 0) return fallback;
  if (nm <= s.wavelength_nm(0)) return s.value(0);
  if (nm >= s.wavelength_nm(n - 1)) return s.value(n - 1);
  int i = 1;
  while (s.wavelength_nm(i) < nm) ++i;
  const double w0 = s.wavelength_nm(i - 1), w1 = s.wavelength_nm(i);
  const double f = (nm - w0) / (w1 - w0);
  return s.value(i - 1) + f * (s.value(i) - s.value(i - 1));
}

// v / |v| with one division instead of Normalize's three: the tracer's every split normalises
// two or three vectors.
inline Vec3 Unit(const Vec3& v) { return v * (1.0 / Length(v)); }

// A fixed transverse basis of a direction (used where a ray is born: the incident ray and a
// Lambertian reflection, and for s at exactly normal incidence, where any s will do).
inline void TransverseBasis(const Vec3& d, Vec3* e1, Vec3* e2) {
  const Vec3 helper = std::abs(d.z) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
  *e1 = Normalize(Cross(helper, d));
  *e2 = Cross(d, *e1);
}

// The s direction of the plane of incidence of `d` on a surface of normal `facing`: d x facing,
// normalised, or at normal incidence (where any s will do) TransverseBasis's first vector.
inline Vec3 SDirection(const Vec3& d, const Vec3& facing) {
  const Vec3 s = Cross(d, facing);
  const double sl = Length(s);
  if (sl >= 1e-12) return s * (1.0 / sl);
  Vec3 any, unused;
  TransverseBasis(d, &any, &unused);
  return any;
}

// Two incoherent fields at an interface (section 2.1), resolved into the s/p basis of the plane
// of incidence (optics.h's convention) with the Fresnel coefficients, before either wave is
// formed: a roulette that follows one child needs only the children's powers and that child's
// fields. `facing` is the unit normal on the incoming side (Dot(d, facing) < 0).
struct InterfaceFrame {
  Vec3 d, facing;
  double n1 = 1.0, n2 = 1.0, ci = 1.0;
  Fresnel f;
  Vec3 s, p_i;
  Complex e1s, e1p, e2s, e2p;
  // The mean over the two fields of |E_s|^2 and of |E_p|^2: a child's power is its coefficients'
  // |.|^2 weighted by these (transmission power-scaled, so |E|^2 stays the power a wave carries).
  double mean_s2 = 0.0, mean_p2 = 0.0;

  double ReflectedPower() const { return std::norm(f.rs) * mean_s2 + std::norm(f.rp) * mean_p2; }
  double TransmittedPower() const {
    if (f.total_internal_reflection) return 0.0;
    const double ts = f.ts_power.real(), tp = f.tp_power.real();
    return ts * ts * mean_s2 + tp * tp * mean_p2;
  }
};
inline void ResolveAtInterface(const Vec3& d, const Vec3& facing, double n1, double n2,
                               const CVec3& e1, const CVec3& e2, InterfaceFrame* out) {
  out->d = d;
  out->facing = facing;
  out->n1 = n1;
  out->n2 = n2;
  out->ci = std::clamp(-Dot(d, facing), 1e-300, 1.0);
  out->f = FresnelCoefficients(n1, n2, out->ci);
  out->s = SDirection(d, facing);
  out->p_i = Cross(out->s, d);
  out->e1s = Project(e1, out->s);
  out->e1p = Project(e1, out->p_i);
  out->e2s = Project(e2, out->s);
  out->e2p = Project(e2, out->p_i);
  out->mean_s2 = 0.5 * (std::norm(out->e1s) + std::norm(out->e2s));
  out->mean_p2 = 0.5 * (std::norm(out->e1p) + std::norm(out->e2p));
}
// The reflected wave: its direction and two fields.
inline void ReflectAtInterface(const InterfaceFrame& fr, Vec3* dir, CVec3* r1, CVec3* r2) {
  *dir = Unit(fr.d + fr.facing * (2.0 * fr.ci));
  const Vec3 p_r = Cross(fr.s, *dir);
  if (fr.f.total_internal_reflection) {
    *r1 = Scaled(fr.s, fr.f.rs * fr.e1s) + Scaled(p_r, fr.f.rp * fr.e1p);
    *r2 = Scaled(fr.s, fr.f.rs * fr.e2s) + Scaled(p_r, fr.f.rp * fr.e2p);
    return;
  }
  // Below the critical angle every coefficient is real (FresnelCoefficients): real times
  // complex, the same values as the complex products but a third of the work at every split.
  const double rs = fr.f.rs.real(), rp = fr.f.rp.real();
  *r1 = Scaled(fr.s, fr.e1s * rs) + Scaled(p_r, fr.e1p * rp);
  *r2 = Scaled(fr.s, fr.e2s * rs) + Scaled(p_r, fr.e2p * rp);
}
// The transmitted wave; only below the critical angle.
inline void TransmitAtInterface(const InterfaceFrame& fr, Vec3* dir, CVec3* t1, CVec3* t2) {
  const double eta = fr.n1 / fr.n2, ct = fr.f.cos_t.real();
  *dir = Unit(fr.d * eta + fr.facing * (eta * fr.ci - ct));
  const Vec3 p_t = Cross(fr.s, *dir);
  const double ts = fr.f.ts_power.real(), tp = fr.f.tp_power.real();
  *t1 = Scaled(fr.s, fr.e1s * ts) + Scaled(p_t, fr.e1p * tp);
  *t2 = Scaled(fr.s, fr.e2s * ts) + Scaled(p_t, fr.e2p * tp);
}

// Both waves at once.
struct InterfaceSplit {
  Vec3 r_dir, t_dir;
  CVec3 r1, r2, t1, t2;
  bool tir = false;  // total internal reflection: no transmitted wave
};
inline void SplitAtInterface(const Vec3& d, const Vec3& facing, double n1, double n2,
                             const CVec3& e1, const CVec3& e2, InterfaceSplit* out) {
  InterfaceFrame fr;
  ResolveAtInterface(d, facing, n1, n2, e1, e2, &fr);
  ReflectAtInterface(fr, &out->r_dir, &out->r1, &out->r2);
  out->tir = fr.f.total_internal_reflection;
  if (!out->tir) TransmitAtInterface(fr, &out->t_dir, &out->t1, &out->t2);
}

// Power of a ray's two incoherent fields (natural light: their mean).
inline double FieldPower(const CVec3& e1, const CVec3& e2) { return 0.5 * (Norm2(e1) + Norm2(e2)); }

}  // namespace gonio::worker

#endif  // GONIO_WORKER_FIELDS_H_
