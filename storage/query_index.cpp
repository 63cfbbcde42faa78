#include "query_index.h"

#include <algorithm>
#include <cmath>

namespace gonio::storage::internal {
namespace {

// Probes per vertex for its value, and their distance from it as a fraction of the cell's
// shortest edge.
constexpr int kVertexProbes = 8;
constexpr double kProbeDistance = 1e-3;
// Levels of subdivision of each fan triangle for the flux-conserving normalisation: down to
// triangles of level kQuadratureDepth (at least one level), the midpoint rule on each; the rule
// is then rescaled to the exact projected solid angle, so only the shape of the linear part is
// integrated approximately (to ~1e-4 of the flux).
constexpr int kQuadratureDepth = 8;
int QuadratureLevels(CellKey key) { return std::clamp(kQuadratureDepth - KeyLevel(key), 1, 6); }

// Barycentric weights of v in the cell, from the rows of [a b c]^-1, clamped and normalised (v
// may lie a rounding outside the cell).
std::array<double, 3> Barycentric(const std::array<Vec3, 3>& inv, const Vec3& v) {
  std::array<double, 3> l = {std::max(0.0, Dot(inv[0], v)), std::max(0.0, Dot(inv[1], v)),
                             std::max(0.0, Dot(inv[2], v))};
  const double s = l[0] + l[1] + l[2];
  if (!(s > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  return {l[0] / s, l[1] / s, l[2] / s};
}

template <typename F>
void Quadrature(const Triangle& t, int levels, const F& f) {
  if (levels == 0) {
    f(Normalize(t.a + t.b + t.c), SolidAngle(t));
    return;
  }
  for (const Triangle& s : Subdivide(t)) Quadrature(s, levels - 1, f);
}

}  // namespace

SampleIndex::SampleIndex(const proto::IncidentSample& sample, bool transmitted, const Rotation& own,
                         int bins)
    : transmitted_(transmitted), bins_(bins) {
  own_z_ = {own.r0.z, own.r1.z, own.r2.z};
  albedo_.assign(size_t(bins), 0.0);
  root_.fill(-1);
  struct Rec {
    const proto::CellRecord* r;
    double projected;
  };
  std::vector<Rec> recs;
  for (const proto::CellRecord& r : sample.records()) {
    if (r.transmitted() != transmitted) continue;
    for (int b = 0; b < bins && b < r.ratio_size(); ++b) albedo_[b] += r.ratio(b);
    if (KeyLevel(r.key()) > kMaxLevel) continue;
    const double p = PolygonProjectedSolidAngle(SurfaceCell(r.key(), own, transmitted));
    if (p > 0) recs.push_back({&r, p});
  }
  if (recs.empty()) return;

  // The quadtree down to every record (records of one flag do not nest: the merge checks).
  std::vector<Triangle> tri;
  auto new_node = [&](const Triangle& t) {
    nodes_.emplace_back();
    tri.push_back(t);
    return int32_t(nodes_.size() - 1);
  };
  for (int r = 0; r < 8; ++r) root_[r] = new_node(CellTriangle(RootKey(r)));
  std::vector<double> flat;  // cell-average BRDF (eq. 9) per cell and bin
  std::vector<int32_t> node_of;
  std::vector<double> mean;  // wavelength-mean ratio per cell
  for (const Rec& rec : recs) {
    const CellKey key = rec.r->key();
    int32_t n = root_[KeyRoot(key)];
    bool nested = false;
    for (int l = 0; l < KeyLevel(key) && !nested; ++l) {
      if (nodes_[n].child < 0) {
        if (nodes_[n].cell >= 0) {
          nested = true;
          break;
        }
        const std::array<Triangle, 4> ch = Subdivide(tri[n]);
        splitters_.emplace_back(ch);
        nodes_[n].splitter = int32_t(splitters_.size() - 1);
        const int32_t first = new_node(ch[0]);
        for (int c = 1; c < 4; ++c) new_node(ch[c]);
        nodes_[n].child = first;
      }
      n = nodes_[n].child + int32_t((key >> (2 * l)) & 3);
    }
    if (nested || nodes_[n].child >= 0 || nodes_[n].cell >= 0) continue;
    nodes_[n].cell = int32_t(cells_.size());
    Cell& c = cells_.emplace_back();
    c.key = key;
    node_of.push_back(n);
    double m = 0;
    for (int b = 0; b < bins; ++b) {
      const double ratio = b < rec.r->ratio_size() ? rec.r->ratio(b) : 0.0;
      flat.push_back(ratio / rec.projected);
      m += std::max(0.0, ratio);
    }
    mean.push_back(bins > 0 ? m / bins : 0.0);
  }

  // Geometry and sampling data.
  double total = 0;
  for (size_t i = 0; i < cells_.size(); ++i) {
    Cell& c = cells_[i];
    const Triangle& t = tri[node_of[i]];
    const double det = Dot(t.a, Cross(t.b, t.c));
    c.inv = {Cross(t.b, t.c) / det, Cross(t.c, t.a) / det, Cross(t.a, t.b) / det};
    SphericalPolygon p = SurfaceCell(c.key, own, transmitted);
    for (int k = 0; k < p.n; ++k) p.v[k] = own.Apply(p.v[k]);
    c.clipped = p;
    c.omega = PolygonSolidAngle(p);
  }
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (cells_[i].omega > 0) total += mean[i];
  }
  flux_ = total;
  double run = 0;
  cdf_.resize(cells_.size());
  for (size_t i = 0; i < cells_.size(); ++i) {
    Cell& c = cells_[i];
    c.probability = total > 0 && c.omega > 0 ? mean[i] / total : 0.0;
    run += c.probability;
    cdf_[i] = run;
  }
  if (!cdf_.empty() && total > 0) {
    for (size_t i = cdf_.size(); i-- > 0;) {  // the last cell with probability ends at 1
      if (cells_[i].probability > 0) {
        for (size_t j = i; j < cdf_.size(); ++j) cdf_[j] = 1.0;
        break;
      }
    }
  }

  // Point values: vertex estimates from the neighbouring cells, then a per-bin scale that
  // conserves the cell's flux (query_index.h).
  coef_.assign(cells_.size() * 3 * size_t(bins), 0.0);
  std::vector<Vec3> centre(cells_.size());
  for (size_t i = 0; i < cells_.size(); ++i) {
    Vec3 sum;
    for (int k = 0; k < cells_[i].clipped.n; ++k) sum += cells_[i].clipped.v[k];
    centre[i] = cells_[i].clipped.n > 0
                    ? Normalize(sum)
                    : Normalize(tri[node_of[i]].a + tri[node_of[i]].b + tri[node_of[i]].c);
  }
  std::vector<double> vertex(3 * size_t(bins));
  for (size_t i = 0; i < cells_.size(); ++i) {
    Cell& c = cells_[i];
    c.coef = i * 3 * size_t(bins);
    const Triangle& t = tri[node_of[i]];
    const std::array<Vec3, 3> v = {t.a, t.b, t.c};
    const double edge = std::min({Length(t.a - t.b), Length(t.b - t.c), Length(t.c - t.a)});
    const double* own_flat = &flat[i * bins];
    bool isolated = true;
    for (int j = 0; j < 3; ++j) {
      double* fv = &vertex[j * size_t(bins)];
      std::fill(fv, fv + bins, 0.0);
      const Vec3 e1 =
          Normalize(Cross(v[j], std::abs(v[j].x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0)));
      const Vec3 e2 = Cross(v[j], e1);
      int valid = 0;
      double weight = 0;
      const double own_dist = Length(centre[i] - v[j]);
      for (int m = 0; m < kVertexProbes; ++m) {
        const double a = 2 * kPi * (m + 0.5) / kVertexProbes;
        const Vec3 p =
            Normalize(v[j] + (e1 * std::cos(a) + e2 * std::sin(a)) * (kProbeDistance * edge));
        if (!OnOwnSide(p)) continue;  // no data below the own horizon
        const int other = Find(p);
        // A cell's mean stands for its value near its centre: weighted by the inverse square
        // of the distance from the vertex to that centre, a large neighbour (whose mean lies
        // far away) does not drown the small ones at the vertex. No record: no light there,
        // standing for a cell of this one's size.
        const double dist = other < 0 ? own_dist : Length(centre[other] - v[j]);
        const double w = 1.0 / (dist * dist);
        weight += w;
        ++valid;
        if (other < 0) continue;
        if (size_t(other) != i && mean[size_t(other)] > 0) isolated = false;
        for (int b = 0; b < bins; ++b) fv[b] += w * flat[size_t(other) * bins + b];
      }
      if (valid == 0) {
        std::copy(own_flat, own_flat + bins, fv);
      } else {
        for (int b = 0; b < bins; ++b) fv[b] /= weight;
      }
    }
    // A record none of whose vertex probes reaches another lit cell (a delta: a smooth pane's
    // pole cell) has no neighbour information; the vertex values above would depend on the
    // vertices' valence alone (a tent). It stays flat, its mean.
    if (isolated) {
      for (int j = 0; j < 3; ++j) std::copy(own_flat, own_flat + bins, &vertex[j * size_t(bins)]);
    }
    // I_j = integral of lambda_j |cos theta_own| dw over the clipped cell.
    std::array<double, 3> integral = {0, 0, 0};
    double sum = 0;
    for (int k = 1; k + 1 < c.clipped.n; ++k) {
      Quadrature({c.clipped.v[0], c.clipped.v[k], c.clipped.v[k + 1]}, QuadratureLevels(c.key),
                 [&](const Vec3& m, double omega) {
                   const double w = omega * std::abs(OwnZ(m));
                   const std::array<double, 3> l = Barycentric(c.inv, m);
                   for (int j = 0; j < 3; ++j) integral[j] += l[j] * w;
                   sum += w;
                 });
    }
    double* g = &coef_[c.coef];
    for (int b = 0; b < bins; ++b) {
      double denom = 0;
      for (int j = 0; j < 3; ++j) denom += vertex[j * size_t(bins) + b] * integral[j];
      // With I_j rescaled to sum to the exact projected solid angle P, flux = flat * P =
      // (flat * sum) * (P / sum); so G_j = F_j * flat * sum / denom conserves it and a constant
      // F gives G = flat exactly up to rounding.
      if (denom > 0 && sum > 0 && own_flat[b] > 0) {
        const double scale = own_flat[b] * sum / denom;
        for (int j = 0; j < 3; ++j) g[j * size_t(bins) + b] = vertex[j * size_t(bins) + b] * scale;
      } else {
        for (int j = 0; j < 3; ++j) g[j * size_t(bins) + b] = own_flat[b];
      }
    }
  }
}

int SampleIndex::Leaf(const Vec3& v) const {
  int32_t n = root_[RootOf(v)];
  while (nodes_[n].child >= 0) n = nodes_[n].child + splitters_[nodes_[n].splitter](v);
  return n;
}

int SampleIndex::Find(const Vec3& v) const {
  if (cells_.empty()) return -1;
  return nodes_[Leaf(v)].cell;
}

void SampleIndex::AddPointValue(int cell, const Vec3& v, double w, double* acc) const {
  const Cell& c = cells_[cell];
  const std::array<double, 3> l = Barycentric(c.inv, v);
  const double* g0 = &coef_[c.coef];
  const double* g1 = g0 + bins_;
  const double* g2 = g1 + bins_;
  for (int b = 0; b < bins_; ++b) acc[b] += w * (l[0] * g0[b] + l[1] * g1[b] + l[2] * g2[b]);
}

double SampleIndex::Density(const Vec3& v) const {
  if (!OnOwnSide(v)) return 0.0;
  const int c = Find(v);
  if (c < 0 || !(cells_[c].probability > 0)) return 0.0;
  return cells_[c].probability / cells_[c].omega;
}

Vec3 SampleIndex::Draw(double u0, double u1, double u2) const {
  const size_t i = std::min<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), u0) - cdf_.begin(),
                                    cdf_.size() - 1);
  const Cell& c = cells_[i];
  const double lo = i ? cdf_[i - 1] : 0.0;
  const double u = std::clamp((u0 - lo) / (cdf_[i] - lo), 0.0, 1.0) * c.omega;
  const SphericalPolygon& p = c.clipped;
  int t = 1;
  for (double acc = 0; t + 2 < p.n; ++t) {
    acc += SolidAngle({p.v[0], p.v[t], p.v[t + 1]});
    if (u < acc) break;
  }
  return SampleSphericalTriangle({p.v[0], p.v[t], p.v[t + 1]}, u1, u2);
}

}  // namespace gonio::storage::internal
