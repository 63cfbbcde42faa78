// Private to storage/: interpolation over incident direction (paper 3.4) -- which sampled
// directions bracket a query, with what weights, and in which frame the query looks up their
// cells.
#ifndef GONIO_STORAGE_INTERPOLATION_H_
#define GONIO_STORAGE_INTERPOLATION_H_

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio::storage::internal {

// A query's bracketing samples: up to four incident samples with positive bilinear weights
// summing to 1 (one when the query is a sampled direction, within 1e-9 degrees).
struct Bracket {
  double theta_deg = 0, phi_deg = 0;  // the query, snapped onto sampled values within 1e-9
  int count = 0;
  std::array<int, 4> incident{};
  std::array<double, 4> weight{};
  // The query's own transforms (3.4): Tr, Tt for specular-frame samples, and per sample the
  // rotation about z a surface-frame sample of an isotropic sphere needs (identity otherwise).
  std::array<Rotation, 2> specular;
  std::array<Rotation, 4> surface;

  // The rotation taking the query's outgoing directions into sample k's capture frame.
  const Rotation& Transform(const proto::BrdfSphere& s, int k, bool transmitted) const {
    return s.incident(incident[k]).frame() == proto::CELL_FRAME_SPECULAR
               ? specular[transmitted ? 1 : 0]
               : surface[k];
  }
};

// Brackets (theta, phi) in degrees by the sphere's sampled grid of incident directions.
// theta must lie in [min, max] of the sampled thetas; phi in [min, max] of the sampled phis
// modulo 360 (a plan covering the circle lists both ends, e.g. 0 and 360) unless only one phi
// was sampled: the sphere is then isotropic and any phi is accepted, the query's own frame doing
// the rotation. At theta = 0 phi means nothing and the smallest sampled phi is used. Errors:
// OUT_OF_RANGE naming the sampled range; FAILED_PRECONDITION for a sphere whose directions are
// not a theta x phi grid, has none, or (with `transforms`) needs Tt without knowing its
// indices. Without `transforms` (albedo only needs the weights) Bracket::specular[1] is unset.
absl::StatusOr<Bracket> BracketIncident(const proto::BrdfSphere& sphere, double theta_deg,
                                        double phi_deg, bool transforms = true);

// The part of capture-frame cell `key` on the outgoing hemisphere of its flag (z >= 0
// reflected, z <= 0 transmitted), mapped to the query's surface frame by rot^-1.
SphericalPolygon SurfaceCell(CellKey key, const Rotation& rot, bool transmitted);

// The records of one incident sample and flag, indexed for point location.
class RecordIndex {
 public:
  RecordIndex(const proto::IncidentSample& sample, bool transmitted);
  // The record whose cell holds capture-frame direction v, or nullptr.
  const proto::CellRecord* Find(const Vec3& v) const;

 private:
  std::vector<std::pair<CellKey, const proto::CellRecord*>> by_key_;  // sorted by key
  int deepest_ = -1;
};

}  // namespace gonio::storage::internal

#endif  // GONIO_STORAGE_INTERPOLATION_H_
