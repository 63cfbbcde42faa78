#include "gonio/worker/microstructure.h"

#include <utility>

#include "geometry.h"
#include "gonio/proto/material_io.h"

namespace gonio::worker {

absl::StatusOr<Microstructure> Microstructure::Build(const proto::Material& material) {
  if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) return s;
  absl::StatusOr<std::unique_ptr<SampleGeometry>> g = SampleGeometry::Build(material);
  if (!g.ok()) return g.status();
  Microstructure m;
  // Media 1 + k are the layers (geometry.h); a sphere lies in the matrix `outside`, a platelet
  // or flake in `matrix`.
  for (const SphereSurface& s : (*g)->spheres()) {
    m.spheres_.push_back({s.shape.center, s.shape.radius, s.outside - 1});
  }
  for (const PlateletBody& p : (*g)->platelets()) {
    PlacedPlatelet q;
    q.center = p.shape.center, q.u = p.shape.u, q.v = p.shape.v, q.n = p.shape.n;
    q.half_width = p.shape.half_width;
    for (int i = 0; i < 4; ++i) q.z[i] = p.shape.z[i];
    q.layer = p.matrix - 1;
    q.flake = p.flake >= 0;
    m.platelets_.push_back(q);
  }
  m.geometry_ = std::shared_ptr<const SampleGeometry>(std::move(*g));
  return m;
}

double Microstructure::tile_width_um() const { return geometry_->tile_width_um(); }
bool Microstructure::periodic() const { return geometry_->periodic(); }
int Microstructure::boundary_count() const {
  return static_cast<int>(geometry_->surfaces().size());
}
double Microstructure::BoundaryMeanZ(int k) const { return geometry_->surfaces()[k].z_um; }
bool Microstructure::BoundaryRough(int k) const {
  return geometry_->surfaces()[k].rough != nullptr;
}
double Microstructure::BoundaryZ(int k, double x, double y) const {
  const Surface& s = geometry_->surfaces()[k];
  return s.z_um + (s.rough ? s.rough->HeightAt(x, y) : 0.0);
}

}  // namespace gonio::worker
