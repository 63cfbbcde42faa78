// Where the worker puts a material's microstructure (issue 30): its layer boundaries, pigment
// spheres, coated mica platelets and metal flakes exactly as the tracer sees them, for clients
// that draw or inspect a sample (`gonio section`). The placement is SampleGeometry::Build's own
// (worker/geometry.cpp, worker/inclusions.cpp): nothing here re-derives a position.
#ifndef GONIO_WORKER_MICROSTRUCTURE_H_
#define GONIO_WORKER_MICROSTRUCTURE_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"

namespace gonio::worker {

class SampleGeometry;

// A sphere as placed (or a periodic image of one straddling a side wall of the tile).
struct PlacedSphere {
  Vec3 center;
  double radius = 0.0;  // um
  int layer = 0;        // index into material.layers
};

// A square platelet or flake as placed (or a periodic image): local frame (u, v, n) at `center`,
// |x|, |y| <= half_width in the (u, v) plane, faces at local heights z[0] < z[1] < z[2] < z[3]
// along n. A coated mica platelet's lower coating is [z0, z1], its mica [z1, z2], its upper
// coating [z2, z3]; a flake (metal) fills [z0, z3].
struct PlacedPlatelet {
  Vec3 center, u, v, n;
  double half_width = 0.0;
  double z[4] = {0, 0, 0, 0};
  int layer = 0;
  bool flake = false;
};

// The sample's geometry, built once; immutable and thread-safe after Build.
class Microstructure {
 public:
  // Validates the material (proto::ValidateMaterial) and builds its geometry as a worker does
  // for a task: INVALID_ARGUMENT naming the field when it is invalid or its inclusions do not
  // fit; INTERNAL for an Embree failure.
  static absl::StatusOr<Microstructure> Build(const proto::Material& material);

  double tile_width_um() const;
  bool periodic() const;
  // Layer boundaries, top to bottom: boundary k < L is the top of layer k, boundary L the bottom
  // of the stack (L = layer count).
  int boundary_count() const;
  double BoundaryMeanZ(int k) const;  // um, 0 at the top, negative below
  bool BoundaryRough(int k) const;
  // Height z of boundary k at (x, y) on the triangulated surface the tracer intersects
  // (periodic in x and y); its mean height for a flat boundary.
  double BoundaryZ(int k, double x, double y) const;

  const std::vector<PlacedSphere>& spheres() const { return spheres_; }
  const std::vector<PlacedPlatelet>& platelets() const { return platelets_; }

 private:
  Microstructure() = default;
  std::shared_ptr<const SampleGeometry> geometry_;
  std::vector<PlacedSphere> spheres_;
  std::vector<PlacedPlatelet> platelets_;
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_MICROSTRUCTURE_H_
