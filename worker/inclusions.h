// Inclusions in a layer's matrix (paper section 4): pigment microspheres (4.1) and TiO2-coated
// mica platelets (4.2), their random placement without overlap, and the exact ray intersections
// in double that refine Embree's float candidates. Private to gonio_worker; no Embree here.
#ifndef GONIO_WORKER_INCLUSIONS_H_
#define GONIO_WORKER_INCLUSIONS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"
#include "height_field.h"

namespace gonio::worker {

// Smallest clearance kept between two inclusions and between an inclusion and a layer boundary
// (um): well above float resolution on a 2 mm tile (~1e-4 um), so Embree's float ordering of
// candidates can never swap two surfaces the double refinement would tell apart.
inline constexpr double kInclusionGapUm = 0.01;

struct SphereInclusion {
  Vec3 center;
  double radius = 0.0;
};

// A square platelet: local frame (u, v, n) at `center`, |x|, |y| <= half_width, and four parallel
// faces at local heights z[0] < z[1] < z[2] < z[3] along n: the lower TiO2 coating is
// [z0, z1], the mica [z1, z2], the upper coating [z2, z3].
struct PlateletInclusion {
  Vec3 center, u, v, n;
  double half_width = 0.0;
  double z[4] = {0, 0, 0, 0};
};

// The slab a layer's inclusions must stay inside: from its bottom boundary (mean height
// z_bottom, optionally rough) to its top (z_top, optionally rough).
struct LayerBounds {
  double z_top = 0.0, z_bottom = 0.0;
  const HeightField* top = nullptr;     // null: flat
  const HeightField* bottom = nullptr;  // null: flat
  // Lowest point of the top and highest of the bottom boundary over a rectangle.
  double TopMin(double x0, double x1, double y0, double y1) const;
  double BottomMax(double x0, double x1, double y0, double y1) const;
};

// Places the spheres of `spec` in the layer: diameters d (1 + spread g), g standard normal, d at
// least 0.2 of the nominal, largest first; centres uniform, redrawn until the sphere overlaps
// nothing already placed (periodic images included when `periodic`) and keeps clear of the
// layer's boundaries (their roughness included). With `periodic` a sphere may straddle a side
// wall; otherwise it stays inside the tile. Deterministic in spec.seed. INVALID_ARGUMENT naming
// `field` (e.g. "layers[0].spheres") when they cannot all be placed.
absl::StatusOr<std::vector<SphereInclusion>> PlaceSpheres(const proto::PigmentSpheres& spec,
                                                          const LayerBounds& layer, double tile_um,
                                                          bool periodic, const std::string& field);

// Places the platelets of `spec` the same way, clear of `spheres` too: per platelet a mica
// thickness uniform in [min, max], coatings of optical_thickness / coating_index on both faces,
// a normal tilted from +z by Gaussian angles about x and y (tilt_sigma_deg each), and a uniform
// rotation about the normal; a platelet that would overlap is redrawn.
absl::StatusOr<std::vector<PlateletInclusion>> PlacePlatelets(
    const proto::Platelets& spec, const LayerBounds& layer, double tile_um, bool periodic,
    const std::vector<SphereInclusion>& spheres, const std::string& field);

// Periodic images of inclusions that straddle a side wall of the tile [0, w]^2: the original
// first, then one copy per wall (and corner) it crosses, shifted by +-w.
std::vector<Vec3> PeriodicOffsets(const Vec3& lo, const Vec3& hi, double tile_um);

// --- Exact intersections in double -------------------------------------------------------------

// Both roots t1 <= t2 of |o + t d - c| = r (d unit), numerically stable; false if none.
bool SphereRoots(const Vec3& o, const Vec3& d, const Vec3& c, double r, double* t1, double* t2);

// Moller-Trumbore in double. Returns t and barycentrics (b1 of vertex b, b2 of vertex c); the hit
// counts when b1, b2, 1 - b1 - b2 are all >= -tolerance.
bool RayTriangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c,
                 double tolerance, double* t, double* b1, double* b2);

// Where a ray from outside enters the platelet's box: entry distance and the face axis (0: x,
// 1: y, 2: z) and side (+1, -1) it enters through; false if it misses or only leaves it (a ray
// starting on the box moving out).
bool PlateletEntry(const PlateletInclusion& p, const Vec3& o, const Vec3& d, double* t, int* axis,
                   int* side);

// Platelet-local coordinates of a world point and direction, and back.
inline Vec3 ToLocal(const PlateletInclusion& p, const Vec3& w) {
  return {Dot(w, p.u), Dot(w, p.v), Dot(w, p.n)};
}
inline Vec3 ToWorld(const PlateletInclusion& p, const Vec3& l) {
  return p.u * l.x + p.v * l.y + p.n * l.z;
}

}  // namespace gonio::worker

#endif  // GONIO_WORKER_INCLUSIONS_H_
