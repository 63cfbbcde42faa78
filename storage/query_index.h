// Private to storage/: the per-sphere index behind BrdfQuery (paper 3.4, 3.5, eq. 9). Built once
// per sphere; immutable afterwards, so any number of threads read it.
//
// Per incident sample and flag (reflected, transmitted) there is a flat quadtree over the record
// cells (point location by three dot products per level, the arithmetic of the capture's own
// partition), and per record:
//  - a point value that is smooth over the cell (item "point values, not only cell averages"):
//    a quadratic in the cell's gnomonic tangent coordinates, fitted by weighted least squares
//    to the cell-average BRDFs (eq. 9, ratio / projected solid angle in the sample's own frame)
//    of the cell and of every cell that meets it at a vertex (probed at 8 directions around
//    each vertex; probes below the own horizon skipped; an empty leaf is a zero at its centre),
//    each at its centre, weighted by 1 / (d^2 + 1/4) with d the distance from the cell's centre
//    in edges; linear, then flat, where the stencil does not determine a quadratic. The fit is
//    read at the six nodes of a quadratic triangle (vertices, edge midpoints), kept
//    non-negative, and the cell holds f = sum_j F_j l_j^2 + sum_{i<j} (4 F_ij - F_i - F_j) l_i
//    l_j in its barycentric coordinates l, scaled per wavelength bin so that its integral of
//    f |cos theta| dw over the cell, clipped to its own hemisphere, equals the record's ratio:
//    each cell's flux is conserved exactly, and a constant BRDF (a Lambertian) stays exactly
//    constant. Against linear interpolation of vertex values this follows a lobe's curvature
//    inside the coarse cells of its flanks (on Walter's exact cell integrals, 3.2% against 8.6%
//    worst on the grid). The value is continuous across an edge only up to the two
//    cells' fits and scales. A record none of whose vertex probes reaches another lit cell (a
//    delta, like a smooth pane's pole cell) has no neighbour to estimate a shape from and stays
//    flat, its cell average.
//  - what importance sampling needs (3.5): the cell clipped to its own hemisphere, in the
//    capture frame, its solid angle and its probability (wavelength-mean ratio over the flag's
//    total), with a cumulative table.
#ifndef GONIO_STORAGE_QUERY_INDEX_H_
#define GONIO_STORAGE_QUERY_INDEX_H_

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "interpolation.h"
#include "sphere_split.h"

namespace gonio::storage::internal {

class SampleIndex {
 public:
  // The records of `sample` with flag `transmitted`; `own` is the sample's own transform (its Tr
  // or Tt; the identity in the surface frame), taking its surface frame to its capture frame.
  SampleIndex(const proto::IncidentSample& sample, bool transmitted, const Rotation& own, int bins);

  bool empty() const { return cells_.empty(); }
  bool transmitted() const { return transmitted_; }
  // z of capture-frame direction v in the sample's own surface frame.
  double OwnZ(const Vec3& v) const { return Dot(own_z_, v); }
  // Whether v (capture frame) lies on the sample's own outgoing hemisphere of its flag.
  bool OnOwnSide(const Vec3& v) const { return transmitted_ ? OwnZ(v) <= 0 : OwnZ(v) >= 0; }

  // The cell holding capture-frame direction v, or -1.
  int Find(const Vec3& v) const;
  // acc[b] += w * f_b(v) for v inside cell `cell`.
  // Returns the point value's sum over the bins (unweighted).
  double AddPointValue(int cell, const Vec3& v, double w, double* acc) const;

  // Wavelength-mean sum of the ratios (the flag's albedo averaged over the bins).
  double flux() const { return flux_; }
  // Per bin sum of the ratios.
  const std::vector<double>& albedo() const { return albedo_; }
  // Density in solid angle (capture frame) of Draw at v: P(cell) / omega(clipped cell) if v is
  // in a cell and on the own side, else 0.
  double Density(const Vec3& v) const;
  // A capture-frame direction drawn from the cells in proportion to their probability, then
  // uniformly in solid angle over the clipped cell (Arvo in each fan triangle).
  Vec3 Draw(double u0, double u1, double u2) const;

  struct Cell {
    CellKey key = 0;
    std::array<Vec3, 3> inv;   // rows of [a b c]^-1: barycentric weights of a direction
    SphericalPolygon clipped;  // capture frame, clipped to the own hemisphere
    double omega = 0;          // its solid angle
    double probability = 0;
    size_t coef = 0;  // coefficient k (l_a^2, l_b^2, l_c^2, l_a l_b, l_b l_c, l_c l_a) of bin
                      // b at coef_[coef + k * bins + b]
  };
  const std::vector<Cell>& cells() const { return cells_; }

 private:
  struct Node {
    int32_t child = -1;     // first of four children, or -1 for a leaf
    int32_t cell = -1;      // leaf: cell index or -1 (no record)
    int32_t splitter = -1;  // interior: index into splitters_
  };
  int Leaf(const Vec3& v) const;

  bool transmitted_ = false;
  int bins_ = 0;
  Vec3 own_z_{0, 0, 1};
  std::array<int32_t, 8> root_{};
  std::vector<Node> nodes_;
  std::vector<ChildSplitter> splitters_;
  std::vector<Cell> cells_;
  std::vector<double> coef_;
  std::vector<double> cdf_;
  double flux_ = 0;
  std::vector<double> albedo_;
};

// For IncidentBrdf's common cells: per bracketing sample of `in` and flag, the rotation taking
// the query's outgoing directions into that sample's capture frame.
struct QueryAccess {
  struct Lookup {
    int incident = 0;
    bool transmitted = false;
    double weight = 0;
    Rotation rotation;
  };
  static absl::StatusOr<std::vector<Lookup>> Lookups(const BrdfQuery& q,
                                                     const proto::Direction& in);
};

// The index of `sphere`, built on first use and kept in a small cache (keyed by the sphere's
// address and a fingerprint of its contents), for the one-shot readers EvaluateBrdf and
// IncidentBrdf. Errors as BrdfQuery::Create's.
absl::StatusOr<std::shared_ptr<const BrdfQuery>> CachedQuery(const proto::BrdfSphere& sphere);

}  // namespace gonio::storage::internal

#endif  // GONIO_STORAGE_QUERY_INDEX_H_
