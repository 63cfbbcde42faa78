// The renderer's view of a BRDF database (paper 3.4 and 3.5): one object built once per loaded
// sphere, then queried for any pair of directions from any number of threads. Evaluate, Sample
// and Pdf take the incident direction per call, so a path tracer hands it whatever direction a
// path arrives from.
//
// Directions are unit vectors in the surface frame, pointing away from the surface (DESIGN.md):
// `in` towards the light (z > 0), `out` towards the viewer (z > 0 reflected, z < 0 transmitted).
// By reciprocity (3.5) f(in, out) = f(out, in) for reflection, so a renderer that knows the view
// direction passes it as `in` and samples the directions light arrives from.
//
// Example (a path tracer's surface hit, wo the direction back to the camera in the local frame):
//
//   absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase("paint.db");
//   absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
//       storage::BrdfQuery::Create(db->sphere);
//   std::vector<double> f((*q)->bins());
//   Vec3 wi = (*q)->ClampIncident(wo);                 // stay inside the sampled theta range
//   if ((*q)->Evaluate(wi, light_dir, f.data()).ok()) { /* f[b] in 1/sr per bin */ }
//   absl::StatusOr<storage::BrdfSample> s = (*q)->Sample(wi, u0, u1, u2);
//   if (s.ok()) { /* s->direction, s->value (= f), s->pdf (solid angle) */ }
#ifndef GONIO_STORAGE_QUERY_H_
#define GONIO_STORAGE_QUERY_H_

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

namespace internal {
struct QueryAccess;
}  // namespace internal

class BrdfQuery {
 public:
  // Indexes `sphere` (which it keeps a copy of): a point-location tree and smooth point values
  // per incident sample and flag (a few seconds for a large database; do it once).
  // FAILED_PRECONDITION for a sphere that is not a theta x phi grid of incident directions or
  // that needs Tt without knowing its indices. Immutable afterwards: every method is
  // thread-safe.
  static absl::StatusOr<std::shared_ptr<const BrdfQuery>> Create(proto::BrdfSphere sphere);

  int bins() const { return int(wavelength_nm_.size()); }
  const std::vector<double>& wavelength_nm() const { return wavelength_nm_; }
  // The sampled range of incident theta in degrees.
  double min_theta_deg() const { return min_theta_deg_; }
  double max_theta_deg() const { return max_theta_deg_; }

  // OK when `in` lies in the sampled range; OUT_OF_RANGE naming the range otherwise. (The
  // sampled range of phi: any when one azimuth was sampled; otherwise the sampled phis modulo
  // 360, round through 360 when they go round the circle.)
  absl::Status CheckIncident(const Vec3& in) const;
  // `in` moved onto the nearest direction of the sampled range (its theta clamped, phi kept),
  // for renderers whose views reach past the sampled thetas.
  Vec3 ClampIncident(const Vec3& in) const;

  // f(in, out) per bin in 1/sr into value[0 .. bins()) (out.z < 0: the BTDF); zero where the
  // sphere has no light. Interpolated over incident direction (3.4) from each bracketing
  // sample's own BRDF, smooth in `out` and conserving every record's flux (query.cpp,
  // query_index.h); at a sampled direction it is that sample's alone. OUT_OF_RANGE when `in`
  // is outside the sampled range (value untouched); INVALID_ARGUMENT for a zero `out`.
  // O(log records) per call, no allocation.
  absl::Status Evaluate(const Vec3& in, const Vec3& out, double* value) const;
  // The density in solid angle with which Sample(in, ...) returns `out`; it integrates to 1
  // over the sphere when there is light (0 everywhere otherwise).
  absl::StatusOr<double> Pdf(const Vec3& in, const Vec3& out) const;
  // An outgoing direction drawn in proportion to the bracketing samples' flux ratios (3.5),
  // from three uniform numbers in [0, 1); value is Evaluate and pdf is Pdf at the direction
  // (pdf > 0). NOT_FOUND when there is no light for `in` (or on the rare rounding that puts a
  // point on the horizon or out of its cell).
  absl::StatusOr<BrdfSample> Sample(const Vec3& in, double u0, double u1, double u2) const;
  // Directional-hemispherical reflectance and transmittance at `in`, per bin: the sampled
  // albedos (sums of ratios) interpolated with the same weights.
  absl::StatusOr<Albedo> AlbedoAt(const Vec3& in) const;

  // The same with the incident direction given by its angles in degrees (what EvaluateBrdf and
  // `gonio eval` pass; the Vec3 forms call these with AnglesOf(in)).
  absl::Status Evaluate(const proto::Direction& in, const Vec3& out, double* value) const;
  absl::StatusOr<double> Pdf(const proto::Direction& in, const Vec3& out) const;
  absl::StatusOr<BrdfSample> Sample(const proto::Direction& in, double u0, double u1,
                                    double u2) const;
  absl::StatusOr<Albedo> AlbedoAt(const proto::Direction& in) const;

  // Polarimetric databases (SamplingPlan.polarimetric, issue 32): whether every record holds its
  // Mueller matrices.
  bool polarimetric() const { return polarimetric_; }
  // The Mueller BRDF of (in, out) per bin, 16 per bin (bin-major, row-major) into
  // mueller[0 .. 16 bins()), 1/sr, in the Stokes frames of storage/mueller.h: s/p of the planes
  // holding the normal and the incident light (travelling along -in) and the exiting light
  // (along out). Element 00 is Evaluate's value; the others are the bracketing cells' normalised
  // matrices (M / M00) mixed with the weights of each cell's share of that value (Evaluate's own
  // interpolation), so the matrix is as continuous as the value and a positive combination of the
  // stored ones (realizable when they are). FAILED_PRECONDITION for a database without Mueller
  // matrices; otherwise the errors of Evaluate.
  absl::Status EvaluateMueller(const proto::Direction& in, const Vec3& out, double* mueller) const;
  // The same in frames of the caller's: x_in (normal to in) and x_out (normal to out) are the
  // x axes of the incident and exiting Stokes frames (each right-handed with its propagation
  // direction, -in and out), the matrix turned into them by Stokes rotations.
  absl::Status EvaluateMueller(const Vec3& in, const Vec3& out, const Vec3& x_in, const Vec3& x_out,
                               double* mueller) const;

  const proto::BrdfSphere& sphere() const { return sphere_; }

 private:
  friend struct internal::QueryAccess;
  struct Impl;
  BrdfQuery() = default;
  std::shared_ptr<const Impl> impl_;
  proto::BrdfSphere sphere_;
  std::vector<double> wavelength_nm_;
  double min_theta_deg_ = 0, max_theta_deg_ = 0;
  bool polarimetric_ = false;
};

// Theta and phi in degrees of a unit direction (phi in [0, 360); 0 at the poles).
proto::Direction AnglesOf(const Vec3& d);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_QUERY_H_
