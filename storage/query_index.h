// Private to storage/: the per-sphere index behind BrdfQuery (paper 3.4, 3.5, eq. 9). Built once
// per sphere; immutable afterwards, so any number of threads read it.
//
// Per incident sample and flag (reflected, transmitted) there is a flat quadtree over the record
// cells (point location by three dot products per level, the arithmetic of the capture's own
// partition), and per record:
//  - a point value continuous over the whole sphere (issue 26; query_index.cpp, Assemble): log f
//    on each leaf is a quadratic in its barycentric coordinates through shared log-values at the
//    sphere's vertices and edge midpoints, plus a bubble l_a l_b l_c per cell and bin that makes
//    the cell's integral of f |cos theta| dw, clipped to its own hemisphere, equal the record's
//    ratio (eq. 9). The shared values are the mean of the cells' estimates: per cell a quadratic
//    fitted by weighted least squares to the cell-average BRDFs (ratio / projected solid angle in
//    the sample's own frame) of the cell and of every cell that meets it at a vertex (probed at 8
//    directions around each vertex; probes below the own horizon skipped; an empty leaf is a zero
//    at its centre; a spike -- a cell 20x brighter than all of them, a smooth top's mirror cell --
//    left out), weighted by 1 / (d^2 + 1/4) with d the distance from the cell's centre in edges,
//    read at its six nodes and scaled to the cell's flux. A constant BRDF stays exactly
//    constant; a record none of whose vertices another lit cell shares (a delta, like a smooth
//    pane's pole cell) and a spike stay flat, their cell average. Empty leaves get point values
//    too, holding at most one captured ray's flux (their zero may be chance).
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
  // Polarimetric records (issue 32): cell `cell`'s Mueller matrices per bin normalised by M00
  // (16 per bin, bin-major, row-major; storage/mueller.h), or null when the records hold none
  // (and for the empty leaves, which come after the records' cells).
  const double* NormalizedMueller(int cell) const {
    const size_t at = size_t(cell) * 16 * size_t(bins_);
    return at < mueller_.size() ? &mueller_[at] : nullptr;
  }
  // The normalised Mueller matrices (16 per bin) at capture-frame direction v = r d inside cell
  // `cell`, in the query's Stokes frames: r is the lookup rotation that took the query's
  // outgoing direction d (its surface frame) to v, x_in and x_out the query's Stokes x axes
  // (its surface frame) of the incident light (normal to the query's k_in) and of the exiting
  // light (normal to d). Continuous over the sphere (query_index.cpp, MuellerNodes): linear in
  // the cell's barycentric coordinates between Mueller BRDFs shared at the leaves' vertices in
  // one smooth frame field, then turned into the frames at v; a delta cell keeps its own matrix.
  // False when the records hold none.
  bool MuellerAt(int cell, const Vec3& v, const Rotation& r, const Vec3& x_in, const Vec3& x_out,
                 double* m) const;
  // Whether cell `cell` is flat as a delta (Cell::delta), and whether any cell is.
  bool IsDelta(int cell) const { return cells_[size_t(cell)].delta; }
  bool HasDeltas() const { return has_deltas_; }

  // Every leaf of the quadtree (the cells with records, point values, and the empty leaves), as
  // capture-frame triangles with their levels: a partition of the sphere as fine as the capture
  // where it is lit. f(const Triangle&, int level).
  template <typename F>
  void ForEachLeaf(const F& f) const {
    if (cells_.empty()) return;
    for (int r = 0; r < 8; ++r) Visit(root_[size_t(r)], CellTriangle(RootKey(r)), 0, f);
  }

  // Wavelength-mean sum of the ratios (the flag's albedo averaged over the bins).
  double flux() const { return flux_; }
  // Per bin sum of the ratios.
  const std::vector<double>& albedo() const { return albedo_; }
  // Density in solid angle (capture frame) of Draw at v: P(cell) / omega(clipped cell) if v is
  // in a cell and on the own side, else 0. deltas: 0 any cell, 1 delta cells only, 2 the rest.
  double Density(const Vec3& v, int deltas = 0) const;
  // A capture-frame direction drawn from the cells in proportion to their probability, then
  // uniformly in solid angle over the clipped cell (Arvo in each fan triangle); *delta (when
  // given) says whether the cell drawn is a delta cell.
  Vec3 Draw(double u0, double u1, double u2, bool* delta = nullptr) const;
  // The angular radius in radians of the lobe's core: the farthest a non-delta cell whose
  // cell-average BRDF is at least 0.3 of the brightest one's lies from that one (0 with no
  // such cell).
  double LobeCoreRadius() const;

  struct Cell {
    CellKey key = 0;
    std::array<Vec3, 3> inv;   // rows of [a b c]^-1: barycentric weights of a direction
    SphericalPolygon clipped;  // capture frame, clipped to the own hemisphere
    double omega = 0;          // its solid angle
    double probability = 0;
    // Flat, its cell average: a spike (a smooth top's mirror cell) or an isolated record (a
    // delta). What it holds is a reflectance concentrated in the cell, not a smooth BRDF.
    bool delta = false;
    size_t coef = 0;  // coefficient k of log f (l_a^2, l_b^2, l_c^2, l_a l_b, l_b l_c,
                      // l_c l_a, l_a l_b l_c) of bin b at coef_[coef + k * bins + b]
  };
  const std::vector<Cell>& cells() const { return cells_; }

 private:
  struct Node {
    int32_t child = -1;     // first of four children, or -1 for a leaf
    int32_t cell = -1;      // leaf: cell index or -1 (no record)
    int32_t splitter = -1;  // interior: index into splitters_
  };
  int Leaf(const Vec3& v) const;
  template <typename F>
  void Visit(int32_t n, const Triangle& t, int level, const F& f) const {
    if (nodes_[size_t(n)].child < 0) {
      f(t, level);
      return;
    }
    const std::array<Triangle, 4> ch = Subdivide(t);
    for (int c = 0; c < 4; ++c) Visit(nodes_[size_t(n)].child + c, ch[size_t(c)], level + 1, f);
  }
  // The shared node values and per-cell bubbles of the point values (query_index.cpp).
  void Assemble(const std::vector<Triangle>& tri, const std::vector<int>& level,
                const std::vector<CellKey>& key_of, const std::vector<int32_t>& node_of,
                const std::vector<double>& flat, const std::vector<double>& spread,
                const std::vector<double>& est, const std::vector<char>& spike, double quantum,
                const Rotation& own);

  // The shared Mueller BRDFs at the leaves' vertices (MuellerAt).
  void MuellerNodes(const std::vector<Triangle>& tri, const std::vector<int>& level,
                    const std::vector<int32_t>& node_of, const std::vector<double>& flat);

  bool transmitted_ = false;
  bool has_deltas_ = false;
  int bins_ = 0;
  Vec3 own_z_{0, 0, 1};
  std::array<int32_t, 8> root_{};
  std::vector<Node> nodes_;
  std::vector<ChildSplitter> splitters_;
  std::vector<Cell> cells_;
  std::vector<double> coef_;
  std::vector<double> mueller_;  // NormalizedMueller's, per cell: empty unless every cell has one
  // MuellerAt's: the sample's own transform and incident light (direction of travel k_in and
  // its Stokes x axis, the fallback horizontal for light along the normal); per vertex node the
  // mean Mueller BRDF of the cells meeting there (16 per bin) in the frames of query_index.cpp's
  // field; per cell its three vertex nodes (-1: a delta, its own matrix).
  Rotation own_;
  Vec3 k_in_{0, 0, -1}, x_in_{0, 1, 0}, horizontal_{-1, 0, 0};
  std::vector<double> node_mueller_;
  std::vector<std::array<int32_t, 3>> cell_nodes_;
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
