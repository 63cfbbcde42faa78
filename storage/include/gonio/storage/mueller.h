// Mueller matrices of polarimetric records (issue 32; DESIGN.md "Polarimetric records").
//
// Convention. A Stokes vector S = (S0, S1, S2, S3) is taken in a frame (x, y, k) of its light,
// right-handed, k the propagation direction, with x = s: the unit vector normal to the plane
// holding k and the surface normal +z, x = normalize(z cross k) (the sign of x does not matter:
// flipping x flips y, and no Stokes component changes). So y = k cross x lies in that plane (p).
// Light travelling along the normal has no such plane: it takes the plane of the incident light's
// azimuth (for theta_i = 0 the plan's phi_i), x = z cross h with h the horizontal direction the
// incident light travels in, (-cos phi_i, -sin phi_i, 0); the mirror exit of a ray at theta_i = 0
// then has the incident frame. The incident light travels along k_i = -wi, the exiting light
// along k_o = wo (the BRDF convention's directions point away from the surface).
// With E = (E_x, E_y) in the tracer's phase convention (a field's phase is +2 pi sigma P):
//   S0 = |E_x|^2 + |E_y|^2, S1 = |E_x|^2 - |E_y|^2, S2 = 2 Re(E_x conj(E_y)),
//   S3 = -2 Im(E_x conj(E_y)),
// so that one interface's reflection, Jones diag(r_s, r_p), has the Mueller matrix of Mitsuba 3's
// mueller::specular_reflection: M00 = (R_s + R_p)/2, M01 = (R_s - R_p)/2, M22 = Re(r_s conj(r_p)),
// M23 = Im(r_s conj(r_p)) = -M32 (x = s, y = p as that module's frames take them).
// A record's Mueller matrix maps the incident Stokes vector (in wi's frame, per unit incident
// power) to the exiting one (in wo's frame): M00 is the power ratio (the record's `ratio`), and
// M = (1/2) A (J kron conj(J)) A^H for a path of Jones matrix J, with A below.
#ifndef GONIO_STORAGE_MUELLER_H_
#define GONIO_STORAGE_MUELLER_H_

#include <array>
#include <cmath>
#include <complex>

#include "gonio/storage/vec3.h"

namespace gonio::storage {

using Mueller = std::array<double, 16>;  // row-major: M[4 * i + j]

// The Stokes frame of light travelling along `k` (unit), `h` the fallback horizontal direction
// for k along the normal (see above). Writes x (s) and y (p).
inline void StokesFrame(const Vec3& k, const Vec3& h, Vec3* x, Vec3* y) {
  Vec3 s = Cross(Vec3(0, 0, 1), k);
  const double l = Length(s);
  if (l > 1e-12) {
    s = s * (1.0 / l);
  } else {
    s = Normalize(Cross(Vec3(0, 0, 1), h));
  }
  *x = s;
  *y = Cross(k, s);
}

// F is a 4x4 complex matrix indexed like J kron conj(J'): F[(2a + b) * 4 + (2c + d)] =
// J[a][c] conj(J'[b][d]). Returns Re((1/2) A F A^H), A the Stokes map above.
inline Mueller MuellerFromKron(const std::complex<double>* f) {
  using C = std::complex<double>;
  static const C kA[4][4] = {{1, 0, 0, 1}, {1, 0, 0, -1}, {0, 1, 1, 0}, {0, C(0, 1), C(0, -1), 0}};
  Mueller m{};
  C af[4][4];  // A F
  for (int i = 0; i < 4; ++i) {
    for (int q = 0; q < 4; ++q) {
      C s = 0;
      for (int p = 0; p < 4; ++p) {
        if (kA[i][p] != C(0)) s += kA[i][p] * f[p * 4 + q];
      }
      af[i][q] = s;
    }
  }
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      C s = 0;
      for (int q = 0; q < 4; ++q) {
        if (kA[j][q] != C(0)) s += af[i][q] * std::conj(kA[j][q]);
      }
      m[4 * i + j] = 0.5 * s.real();
    }
  }
  return m;
}

// Adds w * (J kron conj(K)) to f (16 complex), J and K row-major 2x2.
inline void AddKron(const std::complex<double>* j, const std::complex<double>* k,
                    std::complex<double> w, std::complex<double>* f) {
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      for (int c = 0; c < 2; ++c) {
        const std::complex<double> jac = j[2 * a + c] * w;
        for (int d = 0; d < 2; ++d)
          f[(2 * a + b) * 4 + (2 * c + d)] += jac * std::conj(k[2 * b + d]);
      }
    }
  }
}

// The Mueller matrix of one Jones matrix (row-major 2x2).
inline Mueller MuellerFromJones(const std::complex<double>* j) {
  std::complex<double> f[16] = {};
  AddKron(j, j, 1.0, f);
  return MuellerFromKron(f);
}

// The Mueller matrix of a rotation of the Stokes frame by `angle` (rad) about the propagation
// direction: the new x is cos(angle) x + sin(angle) y. S' = R S.
inline Mueller FrameRotation(double angle) {
  const double c = std::cos(2 * angle), s = std::sin(2 * angle);
  return {1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0, 0, 1};
}

inline Mueller Multiply(const Mueller& a, const Mueller& b) {
  Mueller m{};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[4 * i + k] * b[4 * k + j];
      m[4 * i + j] = s;
    }
  }
  return m;
}

// The angle (rad) by which the frame x `from` turns into `to` about k (both normal to k).
inline double FrameAngle(const Vec3& from, const Vec3& to, const Vec3& k) {
  return std::atan2(Dot(Cross(from, to), k), Dot(from, to));
}

// M in other frames: the incident light's x from `in_from` to `in_to` (about k_in), the exiting
// light's from `out_from` to `out_to` (about k_out): M' = R_out M R_in^-1.
inline Mueller RotateFrames(const Mueller& m, const Vec3& k_in, const Vec3& in_from,
                            const Vec3& in_to, const Vec3& k_out, const Vec3& out_from,
                            const Vec3& out_to) {
  const Mueller r_out = FrameRotation(FrameAngle(out_from, out_to, k_out));
  const Mueller r_in_inv = FrameRotation(-FrameAngle(in_from, in_to, k_in));
  return Multiply(r_out, Multiply(m, r_in_inv));
}

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_MUELLER_H_
