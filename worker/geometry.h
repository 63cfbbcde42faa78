// Microstructure geometry of a sample on Embree (DESIGN.md, "The optics model"): interfaces are
// triangle meshes over the periodic square tile [0, W]^2; Embree finds the next hit and it is
// refined in double against the exact primitive. Private to gonio_worker; the only file that
// includes embree3/rtcore.h is geometry.cpp.
#ifndef GONIO_WORKER_GEOMETRY_H_
#define GONIO_WORKER_GEOMETRY_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"

namespace gonio::worker {

// Medium numbering of a layered sample: 0 is the ambient medium above z = 0, 1 + k is
// material.layers(k), 1 + L the backing half-space below the last layer (L = layer count; no
// such medium for a LAMBERTIAN backing, which is an opaque surface).
//
// Surface k < L is the top of layer k, between media k and k + 1; surface L is the bottom of the
// stack, between medium L and the backing (or the Lambertian reflector itself).
struct Surface {
  enum class Kind { kFresnel, kLambertian };
  Kind kind = Kind::kFresnel;
  int upper = 0;   // medium above (the side the normal +z points into)
  int lower = -1;  // medium below; -1 for an opaque (Lambertian) surface
  // The exact primitive. Flat only for now: the plane z = z_um. Rough height fields later keep
  // their own exact description here, addressed by the same surface index.
  double z_um = 0.0;
};

// Where a ray next meets something, all in double.
struct Event {
  enum class Kind {
    kSurface,  // hit surface `surface` at `point` after `distance`
    kSide,     // reached a side wall of the tile; `point` is where it re-enters on the opposite
               // wall (TILE) and `lattice_shift` the lattice vector to add to the ray's
               // accumulated shift so its unwrapped position stays continuous
    kEscape,   // left the sample region for good (up through the ambient, down through the
               // backing) at `point`
    kMiss,     // no event found where one must exist (the ray cannot be traced)
  };
  Kind kind = Kind::kMiss;
  double distance = 0.0;  // geometric, um
  Vec3 point;
  int surface = -1;
  Vec3 lattice_shift;
};

class SampleGeometry {
 public:
  // Builds the interfaces of a (validated) layered material on a new Embree device. Embree
  // errors become a status (INTERNAL); never aborts.
  static absl::StatusOr<std::unique_ptr<SampleGeometry>> FromLayers(
      const proto::Material& material);

  ~SampleGeometry();
  SampleGeometry(const SampleGeometry&) = delete;
  SampleGeometry& operator=(const SampleGeometry&) = delete;

  // The next event of a ray at `origin` (inside the tile, x and y in [0, W]) travelling along the
  // unit vector `dir` in medium `medium`. Surfaces that do not bound the medium are ignored, and
  // so is a zero-distance hit on the surface the ray starts on. Thread-safe.
  Event Next(const Vec3& origin, const Vec3& dir, int medium) const;

  // Unit normal of a surface at a point on it, pointing up (into the upper medium).
  Vec3 Normal(int surface, const Vec3& point) const;

  const std::vector<Surface>& surfaces() const { return surfaces_; }
  int media() const { return media_; }
  double tile_width_um() const { return tile_width_; }
  bool periodic() const { return periodic_; }

  // OK unless Embree reported an error since construction (e.g. while tracing).
  absl::Status status() const;

 private:
  struct Embree;
  SampleGeometry() = default;

  std::vector<Surface> surfaces_;
  int media_ = 0;
  double tile_width_ = 0.0;
  bool periodic_ = true;
  double top_z_ = 0.0;     // highest point of the top surface: above it the ambient is empty
  double bottom_z_ = 0.0;  // lowest point of the bottom surface
  std::unique_ptr<Embree> embree_;
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_GEOMETRY_H_
