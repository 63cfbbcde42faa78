// Private to storage/: interpolation over incident direction (paper 3.4) -- which sampled
// directions bracket a query and with what weights -- and the geometry helpers the query index
// (query_index.h) shares with the readers.
#ifndef GONIO_STORAGE_INTERPOLATION_H_
#define GONIO_STORAGE_INTERPOLATION_H_

#include <vector>

#include "absl/container/inlined_vector.h"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio::storage::internal {

// One bracketing incident sample of a query, with its weight.
struct BracketEntry {
  int incident = 0;
  double weight = 0;
  // A theta = 0 sample of a sphere with several azimuths: it is looked up in its own azimuthal
  // frame (see IncidentGrid::Locate).
  bool normal_row = false;
};

// A query's bracketing samples: positive weights summing to 1 (one entry of weight 1 when the
// query is a sampled direction within 1e-9 degrees).
struct Bracket {
  double theta_deg = 0, phi_deg = 0;  // the query, snapped onto sampled values within 1e-9
  absl::InlinedVector<BracketEntry, 4> entries;
  // Where it lies on the grid: between sampled thetas theta_index and theta_index + 1 at
  // fraction theta_t (0 on a sampled theta), and between phi columns phi_a and phi_b at
  // fraction phi_t (one column, 0, when the sphere is isotropic).
  int theta_index = 0, phi_a = 0, phi_b = 0;
  double theta_t = 0, phi_t = 0;
};

// The sampled directions of a sphere as a theta x phi grid, for bracketing in O(log n).
class IncidentGrid {
 public:
  // FAILED_PRECONDITION for a sphere with no directions or whose directions are not a theta x
  // phi grid.
  static absl::StatusOr<IncidentGrid> Create(const proto::BrdfSphere& sphere);

  // Bilinear weights (3.4) of the samples bracketing (theta, phi) in degrees. theta must lie in
  // [min, max] of the sampled thetas. One sampled phi of a sphere whose orientation is not FIXED
  // (BrdfSphere.orientation): the sphere is isotropic and any phi is accepted (the query's own
  // frame does the rotation). One of a FIXED sphere: that phi only (any at theta 0), else
  // OUT_OF_RANGE: one realisation as placed is not turned as if isotropic. Several: phi is taken
  // modulo 360 into [min, max] of the sampled phis; when the sampled phis go round the circle (the
  // gap from the last back to the first is no wider than the widest gap between neighbours) the
  // last and the first (+ 360) bracket the rest, so a plan need not list 360. The theta = 0 row of
  // such a sphere is one physical direction sampled once per phi: it enters with its theta weight
  // shared equally by all its phis (each in its own frame), so the value is continuous through
  // theta = 0 whatever phi the query approaches from. Errors: OUT_OF_RANGE naming the range.
  absl::StatusOr<Bracket> Locate(double theta_deg, double phi_deg) const;

  // One sampled azimuth of an isotropic sphere (see Locate).
  bool isotropic() const { return isotropic_; }
  const std::vector<double>& thetas() const { return thetas_; }
  const std::vector<double>& phis() const { return phis_; }
  // The incident sample at sampled theta `a` and phi `b`.
  int incident(size_t a, size_t b) const { return grid_[a * phis_.size() + b]; }
  double min_theta_deg() const { return thetas_.front(); }
  double max_theta_deg() const { return thetas_.back(); }

 private:
  std::vector<double> thetas_, phis_;  // sorted, distinct
  std::vector<int> grid_;              // [theta index * phis + phi index] -> incident index
  bool wrap_ = false;
  bool isotropic_ = false;
};

// Per bin sums of one sample's ratios, reflected into *r and transmitted into *t (resized to
// `bins`), in record order: the sampled albedo.
void RatioSums(const proto::IncidentSample& s, size_t bins, std::vector<double>* r,
               std::vector<double>* t);

// Rotation by angle_deg about +z.
Rotation AboutZ(double angle_deg);
// a * b: b applied first.
Rotation Compose(const Rotation& a, const Rotation& b);
Rotation Transpose(const Rotation& r);

// The part of capture-frame cell `key` on the outgoing hemisphere of its flag (z >= 0
// reflected, z <= 0 transmitted), mapped to the query's surface frame by rot^-1.
SphericalPolygon SurfaceCell(CellKey key, const Rotation& rot, bool transmitted);

}  // namespace gonio::storage::internal

#endif  // GONIO_STORAGE_INTERPOLATION_H_
