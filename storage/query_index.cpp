#include "query_index.h"

#include <algorithm>
#include <cmath>

#include "absl/container/inlined_vector.h"

namespace gonio::storage::internal {
namespace {

// Probes per vertex for its value, and their distance from it as a fraction of the cell's
// shortest edge.
constexpr int kVertexProbes = 8;
constexpr double kProbeDistance = 1e-3;
// Nodes of the quadratic point value: three vertices, three edge midpoints.
constexpr int kNodes = 6;
// Levels of subdivision of each fan triangle for the flux-conserving normalisation: down to
// triangles of level kQuadratureDepth (at least one level), the edge-midpoint rule on each; the
// rule is then rescaled to the exact projected solid angle, so only the shape of the quadratic
// is integrated approximately.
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
    // The edge-midpoint rule, exact for quadratics on a flat triangle.
    const double w = SolidAngle(t) / 3;
    f(Normalize(t.a + t.b), w);
    f(Normalize(t.b + t.c), w);
    f(Normalize(t.c + t.a), w);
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

  // Point values (query_index.h): per cell a quadratic fitted by least squares to the cell
  // averages of the cell and of those meeting it at its vertices, read at the six nodes of a
  // quadratic triangle, then a per-bin scale that conserves the cell's flux.
  coef_.assign(cells_.size() * kNodes * size_t(bins), 0.0);
  std::vector<Vec3> centre(cells_.size());
  for (size_t i = 0; i < cells_.size(); ++i) {
    Vec3 sum;
    for (int k = 0; k < cells_[i].clipped.n; ++k) sum += cells_[i].clipped.v[k];
    centre[i] = cells_[i].clipped.n > 0
                    ? Normalize(sum)
                    : Normalize(tri[node_of[i]].a + tri[node_of[i]].b + tri[node_of[i]].c);
  }
  struct Neighbour {
    int32_t leaf;  // a record's cell or an empty leaf
    int cell;      // the record, or -1: no light there, a zero
    Vec3 centre;
  };
  std::vector<double> node(kNodes * size_t(bins));
  for (size_t i = 0; i < cells_.size(); ++i) {
    Cell& c = cells_[i];
    c.coef = i * kNodes * size_t(bins);
    const Triangle& t = tri[node_of[i]];
    const std::array<Vec3, 3> v = {t.a, t.b, t.c};
    const double edge = std::min({Length(t.a - t.b), Length(t.b - t.c), Length(t.c - t.a)});
    const double* own_flat = &flat[i * bins];
    // The stencil: the own cell and every leaf met by probes around its vertices.
    absl::InlinedVector<Neighbour, 3 * kVertexProbes + 1> nb;
    nb.push_back({node_of[i], int(i), centre[i]});
    bool isolated = true;
    for (int j = 0; j < 3; ++j) {
      const Vec3 e1 =
          Normalize(Cross(v[j], std::abs(v[j].x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0)));
      const Vec3 e2 = Cross(v[j], e1);
      for (int m = 0; m < kVertexProbes; ++m) {
        const double a = 2 * kPi * (m + 0.5) / kVertexProbes;
        const Vec3 p =
            Normalize(v[j] + (e1 * std::cos(a) + e2 * std::sin(a)) * (kProbeDistance * edge));
        if (!OnOwnSide(p)) continue;  // no data below the own horizon
        const int32_t leaf = Leaf(p);
        bool seen = false;
        for (const Neighbour& n : nb) seen |= n.leaf == leaf;
        if (seen) continue;
        const int other = nodes_[leaf].cell;
        if (other >= 0 && mean[size_t(other)] > 0) isolated = false;
        const Triangle& lt = tri[size_t(leaf)];
        nb.push_back(
            {leaf, other, other >= 0 ? centre[size_t(other)] : Normalize(lt.a + lt.b + lt.c)});
      }
    }
    // The nodes: vertices a, b, c, then the midpoints of ab, bc, ca.
    const std::array<Vec3, kNodes> at = {
        v[0], v[1], v[2], Normalize(v[0] + v[1]), Normalize(v[1] + v[2]), Normalize(v[2] + v[0])};
    std::fill(node.begin(), node.end(), 0.0);
    if (isolated) {
      // No neighbour information (a delta, like a smooth pane's pole cell): flat, its mean.
      for (int j = 0; j < kNodes; ++j)
        std::copy(own_flat, own_flat + bins, &node[j * size_t(bins)]);
    } else {
      // Gnomonic coordinates about the own centre in units of the edge; weights fall off with
      // the distance from the centre so that the fit is local.
      const Vec3 o = centre[i];
      const Vec3 e1 = Normalize(Cross(o, std::abs(o.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0)));
      const Vec3 e2 = Cross(o, e1);
      auto coords = [&](const Vec3& x) {
        const double z = std::max(Dot(x, o), 1e-6);
        return std::array<double, 2>{Dot(x, e1) / (z * edge), Dot(x, e2) / (z * edge)};
      };
      auto basis = [](const std::array<double, 2>& u, int k, double* out) {
        const double all[6] = {1.0, u[0], u[1], u[0] * u[0], u[0] * u[1], u[1] * u[1]};
        std::copy(all, all + k, out);
      };
      // Quadratic where the stencil determines one, else linear, else the mean.
      for (int k : {6, 3, 1}) {
        if (int(nb.size()) < k + (k > 1 ? 1 : 0)) continue;
        double ata[6][12] = {};
        absl::InlinedVector<std::array<double, 7>, 3 * kVertexProbes + 1> rows;
        for (const Neighbour& n : nb) {
          std::array<double, 7> r{};
          basis(coords(n.centre), k, r.data());
          const double d2 = Dot(n.centre - o, n.centre - o) / (edge * edge);
          r[6] = 1.0 / (d2 + 0.25);
          for (int a = 0; a < k; ++a) {
            for (int b = 0; b < k; ++b) ata[a][b] += r[6] * r[a] * r[b];
          }
          rows.push_back(r);
        }
        // Gauss-Jordan with partial pivoting on [A^T W A | I], by hand: a 6 x 6 system per cell,
        // solved once when the index is built. Eigen would do it (it is in the build as Ceres's
        // dependency, for client/fit) but storage does not depend on it yet.
        for (int a = 0; a < k; ++a) ata[a][k + a] = 1.0;
        const double scale0 = ata[0][0];
        bool ok = true;
        for (int col = 0; col < k && ok; ++col) {
          int piv = col;
          for (int r = col + 1; r < k; ++r) {
            if (std::abs(ata[r][col]) > std::abs(ata[piv][col])) piv = r;
          }
          if (!(std::abs(ata[piv][col]) > 1e-9 * scale0)) {
            ok = false;
            break;
          }
          for (int x = 0; x < 2 * k; ++x) std::swap(ata[col][x], ata[piv][x]);
          const double inv = 1.0 / ata[col][col];
          for (int x = 0; x < 2 * k; ++x) ata[col][x] *= inv;
          for (int r = 0; r < k; ++r) {
            if (r == col || ata[r][col] == 0) continue;
            const double f = ata[r][col];
            for (int x = 0; x < 2 * k; ++x) ata[r][x] -= f * ata[col][x];
          }
        }
        if (!ok) continue;
        for (int j = 0; j < kNodes; ++j) {
          double bj[6], mb[6] = {};
          basis(coords(at[j]), k, bj);
          for (int a = 0; a < k; ++a) {
            for (int b = 0; b < k; ++b) mb[a] += bj[b] * ata[b][k + a];
          }
          double* fj = &node[j * size_t(bins)];
          for (size_t n = 0; n < nb.size(); ++n) {
            if (nb[n].cell < 0) continue;
            double w = 0;
            for (int a = 0; a < k; ++a) w += mb[a] * rows[n][a];
            w *= rows[n][6];
            const double* f = &flat[size_t(nb[n].cell) * bins];
            for (int b = 0; b < bins; ++b) fj[b] += w * f[b];
          }
        }
        break;
      }
      // Non-negative nodes, and midpoints at least a quarter of the sum of their edge's
      // vertices: with f = sum_j F_j l_j^2 + sum_{i<j} (4 F_ij - F_i - F_j) l_i l_j the
      // quadratic is then non-negative over the whole cell.
      for (int b = 0; b < bins; ++b) {
        for (int j = 0; j < kNodes; ++j)
          node[j * size_t(bins) + b] = std::max(0.0, node[j * size_t(bins) + b]);
        for (int e = 0; e < 3; ++e) {
          double& m = node[(3 + e) * size_t(bins) + b];
          m = std::max(
              m, 0.25 * (node[e * size_t(bins) + b] + node[((e + 1) % 3) * size_t(bins) + b]));
        }
      }
    }
    // I_k = integral of basis_k |cos theta_own| dw over the clipped cell, basis l_j^2 (j = a,
    // b, c) and l_a l_b, l_b l_c, l_c l_a.
    std::array<double, kNodes> integral{};
    double sum = 0;
    for (int k = 1; k + 1 < c.clipped.n; ++k) {
      Quadrature({c.clipped.v[0], c.clipped.v[k], c.clipped.v[k + 1]}, QuadratureLevels(c.key),
                 [&](const Vec3& m, double omega) {
                   const double w = omega * std::abs(OwnZ(m));
                   const std::array<double, 3> l = Barycentric(c.inv, m);
                   integral[0] += l[0] * l[0] * w;
                   integral[1] += l[1] * l[1] * w;
                   integral[2] += l[2] * l[2] * w;
                   integral[3] += l[0] * l[1] * w;
                   integral[4] += l[1] * l[2] * w;
                   integral[5] += l[2] * l[0] * w;
                   sum += w;
                 });
    }
    double* g = &coef_[c.coef];
    for (int b = 0; b < bins; ++b) {
      std::array<double, kNodes> h;  // coefficients of the basis
      for (int j = 0; j < 3; ++j) h[j] = node[j * size_t(bins) + b];
      for (int e = 0; e < 3; ++e) {
        h[3 + e] = 4 * node[(3 + e) * size_t(bins) + b] - node[e * size_t(bins) + b] -
                   node[((e + 1) % 3) * size_t(bins) + b];
      }
      double denom = 0;
      for (int j = 0; j < kNodes; ++j) denom += h[j] * integral[j];
      // With the integrals rescaled to the exact projected solid angle P, flux = flat * P =
      // (flat * sum) * (P / sum); so scaling by flat * sum / denom conserves it, and constant
      // nodes F give f = F (sum l_j)^2 = F, hence flat exactly up to rounding.
      if (denom > 0 && sum > 0 && own_flat[b] > 0) {
        const double scale = own_flat[b] * sum / denom;
        for (int j = 0; j < kNodes; ++j) g[j * size_t(bins) + b] = h[j] * scale;
      } else {
        for (int j = 0; j < 3; ++j) g[j * size_t(bins) + b] = own_flat[b];
        for (int j = 3; j < kNodes; ++j) g[j * size_t(bins) + b] = 2 * own_flat[b];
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

double SampleIndex::AddPointValue(int cell, const Vec3& v, double w, double* acc) const {
  const Cell& c = cells_[cell];
  const std::array<double, 3> l = Barycentric(c.inv, v);
  const double q[kNodes] = {l[0] * l[0], l[1] * l[1], l[2] * l[2],
                            l[0] * l[1], l[1] * l[2], l[2] * l[0]};
  const double* g = &coef_[c.coef];
  const size_t n = size_t(bins_);
  double sum = 0;
  for (size_t b = 0; b < n; ++b) {
    const double f = q[0] * g[b] + q[1] * g[n + b] + q[2] * g[2 * n + b] + q[3] * g[3 * n + b] +
                     q[4] * g[4 * n + b] + q[5] * g[5 * n + b];
    sum += f;
    acc[b] += w * f;
  }
  return sum;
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
