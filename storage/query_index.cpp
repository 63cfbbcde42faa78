#include "query_index.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <limits>
#include <unordered_map>

#include "absl/container/inlined_vector.h"
#include "gonio/storage/cubature.h"
#include "gonio/storage/mueller.h"

namespace gonio::storage::internal {
namespace {

// Probes per vertex for its value, and their distance from it as a fraction of the cell's
// shortest edge.
constexpr int kVertexProbes = 8;
constexpr double kProbeDistance = 1e-3;
// Nodes of the quadratic point value: three vertices, three edge midpoints; the stored
// coefficients add the cell's bubble l_a l_b l_c.
constexpr int kNodes = 6;
constexpr int kCoefs = 7;
// Levels of subdivision of each fan triangle for the integrals of the quadratic basis that scale
// each cell's fit to its flux (its estimates of the shared values): down to triangles of level
// kQuadratureDepth (at least one level), a cubic-exact rule on each.
constexpr int kQuadratureDepth = 8;
// The flux normalisation's quadrature (Assemble): the leaf subdivided where log f spans more than
// kFluxSpread over a triangle, unless the triangle's share of the leaf times its largest f over
// the leaf's is below kFluxNegligible (at least one level, at most kFluxQuadratureMaxLevels),
// Dunavant's degree-8 rule on each.
constexpr double kFluxSpread = 1.0;
constexpr double kFluxNegligible = 1e-4;
// ... and always down to triangles of this level of the sphere, so that the solid angle's and
// the cosine's variation over each is held by the rule.
constexpr int kFluxMinLevel = 3;
constexpr int kFluxQuadratureMaxLevels = 6;
// Node values no lower than this fraction of the bin's peak cell average; log f of a dark flat
// cell; the bubble's largest magnitude (Assemble).
constexpr double kLogFloor = 1e-9;
// An empty leaf where the point values would bring this many captured rays is dark (Assemble).
constexpr double kDarkRays = 10.0;
// How far (in log f) an edge's quadratic may rise above its three node values (Assemble).
constexpr double kOvershoot = 0.1;
constexpr double kLogZero = -745.0;
constexpr double kMaxBubble = 5000.0;
// A lit cell this many times brighter than every lit cell at its vertices is a spike (Assemble).
constexpr double kSpike = 20.0;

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
    // The seven-point rule exact for cubics on a flat triangle (vertices 3/60, edge midpoints
    // 8/60, centroid 27/60): the quadratic and the cubic bubble l_a l_b l_c of the point values.
    const double w = SolidAngle(t) / 60;
    f(t.a, 3 * w);
    f(t.b, 3 * w);
    f(t.c, 3 * w);
    f(Normalize(t.a + t.b), 8 * w);
    f(Normalize(t.b + t.c), 8 * w);
    f(Normalize(t.c + t.a), 8 * w);
    f(Normalize(t.a + t.b + t.c), 27 * w);
    return;
  }
  for (const Triangle& s : Subdivide(t)) Quadrature(s, levels - 1, f);
}

// A direction's exact bits: the geodesic sphere's shared vertices and edge midpoints are computed
// by the same Normalize(a + b) from the same parents wherever they appear (octant roots
// included), so equal directions are equal bit for bit.
struct Bits {
  uint64_t x, y, z;
  bool operator==(const Bits& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct BitsHash {
  size_t operator()(const Bits& b) const {
    uint64_t h = b.x * 0x9E3779B97F4A7C15ull;
    h ^= (b.y + (h << 6) + (h >> 2)) * 0xC2B2AE3D27D4EB4Full;
    h ^= (b.z + (h << 6) + (h >> 2)) * 0x165667B19E3779F9ull;
    return size_t(h);
  }
};
Bits BitsOf(const Vec3& v) {
  Bits b;
  std::memcpy(&b.x, &v.x, 8);
  std::memcpy(&b.y, &v.y, 8);
  std::memcpy(&b.z, &v.z, 8);
  return b;
}

// A shared coefficient as a non-negative combination of the free ones.
struct Term {
  int unknown;
  double weight;
};
using Combo = absl::InlinedVector<Term, 4>;
Combo Mix(std::initializer_list<std::pair<const Combo*, double>> parts) {
  Combo out;
  for (const auto& [c, w] : parts) {
    for (const Term& t : *c) {
      bool merged = false;
      for (Term& o : out) {
        if (o.unknown == t.unknown) {
          o.weight += w * t.weight;
          merged = true;
          break;
        }
      }
      if (!merged) out.push_back({t.unknown, w * t.weight});
    }
  }
  return out;
}

// The integrals over a cell clipped to the own hemisphere of |cos theta_own| times the basis
// l_a^2, l_b^2, l_c^2, l_a l_b, l_b l_c, l_c l_a, l_a l_b l_c (in `integral`), and of |cos| alone
// (returned): the quadrature the flux normalisation uses.
double BasisIntegrals(const SphericalPolygon& clipped, const std::array<Vec3, 3>& inv, int levels,
                      const Vec3& own_z, std::array<double, kCoefs>* integral) {
  integral->fill(0.0);
  double sum = 0;
  for (int k = 1; k + 1 < clipped.n; ++k) {
    Quadrature({clipped.v[0], clipped.v[k], clipped.v[k + 1]}, levels,
               [&](const Vec3& m, double omega) {
                 const double w = omega * std::abs(Dot(own_z, m));
                 const std::array<double, 3> l = Barycentric(inv, m);
                 (*integral)[0] += l[0] * l[0] * w;
                 (*integral)[1] += l[1] * l[1] * w;
                 (*integral)[2] += l[2] * l[2] * w;
                 (*integral)[3] += l[0] * l[1] * w;
                 (*integral)[4] += l[1] * l[2] * w;
                 (*integral)[5] += l[2] * l[0] * w;
                 (*integral)[6] += l[0] * l[1] * l[2] * w;
                 sum += w;
               });
  }
  return sum;
}

}  // namespace

SampleIndex::SampleIndex(const proto::IncidentSample& sample, bool transmitted, const Rotation& own,
                         int bins)
    : transmitted_(transmitted), bins_(bins) {
  own_z_ = {own.r0.z, own.r1.z, own.r2.z};
  own_ = own;
  {
    // The capture's incident Stokes frame (storage/mueller.h; the worker's Task's
    // incident_horizontal for light along the normal).
    const double phi = Radians(sample.incident().phi_deg());
    horizontal_ = {-std::cos(phi), -std::sin(phi), 0.0};
    k_in_ = -DirectionFromAngles(sample.incident().theta_deg(), sample.incident().phi_deg());
    Vec3 y;
    StokesFrame(k_in_, horizontal_, &x_in_, &y);
  }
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
  std::vector<int> level;       // of each quadtree node
  std::vector<CellKey> key_of;  // of each quadtree node
  auto new_node = [&](const Triangle& t, int l, CellKey k) {
    nodes_.emplace_back();
    tri.push_back(t);
    level.push_back(l);
    key_of.push_back(k);
    return int32_t(nodes_.size() - 1);
  };
  for (int r = 0; r < 8; ++r) root_[r] = new_node(CellTriangle(RootKey(r)), 0, RootKey(r));
  std::vector<double> flat;    // cell-average BRDF (eq. 9) per cell and bin
  std::vector<double> spread;  // its Monte Carlo standard error
  std::vector<int32_t> node_of;
  std::vector<double> mean;  // wavelength-mean ratio per cell
  double rays = 0;           // captured by the records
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
        const int32_t first = new_node(ch[0], l + 1, ChildKey(key_of[size_t(n)], 0));
        for (int c = 1; c < 4; ++c) new_node(ch[c], l + 1, ChildKey(key_of[size_t(n)], c));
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
      const double var = b < rec.r->variance_size() ? rec.r->variance(b) : 0.0;
      spread.push_back(std::sqrt(std::max(0.0, var)) / rec.projected);
      m += std::max(0.0, ratio);
    }
    mean.push_back(bins > 0 ? m / bins : 0.0);
    rays += double(rec.r->ray_count());
    if (rec.r->mueller_size() == 16 * bins) {
      for (int b = 0; b < bins; ++b) {
        const double m00 = rec.r->mueller(16 * b);
        for (int k = 0; k < 16; ++k) {
          mueller_.push_back(m00 > 0 ? rec.r->mueller(16 * b + k) / m00 : (k == 0 ? 1.0 : 0.0));
        }
      }
    }
  }
  // Every record's cell has its matrices, or none has (NormalizedMueller).
  if (mueller_.size() != cells_.size() * 16 * size_t(bins)) mueller_.clear();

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
  // quadratic triangle -- the estimates -- then one shared value per node of the sphere and a
  // bubble per cell that conserves its flux (Assemble).
  std::vector<double> est(cells_.size() * kNodes * size_t(bins), 0.0);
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
  // The stencils first: the own cell and every leaf met by probes around its vertices.
  using Stencil = absl::InlinedVector<Neighbour, 3 * kVertexProbes + 1>;
  std::vector<Stencil> stencil(cells_.size());
  for (size_t i = 0; i < cells_.size(); ++i) {
    const Triangle& t = tri[node_of[i]];
    const std::array<Vec3, 3> v = {t.a, t.b, t.c};
    const double edge = std::min({Length(t.a - t.b), Length(t.b - t.c), Length(t.c - t.a)});
    Stencil& nb = stencil[i];
    nb.push_back({node_of[i], int(i), centre[i]});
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
        const Triangle& lt = tri[size_t(leaf)];
        nb.push_back(
            {leaf, other, other >= 0 ? centre[size_t(other)] : Normalize(lt.a + lt.b + lt.c)});
      }
    }
  }
  // Spikes: lit cells brighter than kSpike times every lit cell of their stencil (the mirror cell
  // of a smooth top over a paint's body light). No neighbour's fit sees one -- it would bend the
  // body light's shape towards a delta -- and Assemble carries its flux in its bubble.
  std::vector<double> fmean(cells_.size(), 0.0);  // wavelength-mean cell-average BRDF
  for (size_t i = 0; i < cells_.size(); ++i) {
    for (int b = 0; b < bins; ++b) fmean[i] += std::max(0.0, flat[i * bins + b]) / bins;
  }
  std::vector<char> spike(cells_.size(), 0);
  for (size_t i = 0; i < cells_.size(); ++i) {
    double near = 0;
    bool lit = false;
    for (size_t n = 1; n < stencil[i].size(); ++n) {
      const int other = stencil[i][n].cell;
      if (other < 0 || !(fmean[size_t(other)] > 0)) continue;
      lit = true;
      near = std::max(near, fmean[size_t(other)]);
    }
    spike[i] = lit && fmean[i] > kSpike * near;
  }
  std::vector<double> node(kNodes * size_t(bins));
  for (size_t i = 0; i < cells_.size(); ++i) {
    const Triangle& t = tri[node_of[i]];
    const std::array<Vec3, 3> v = {t.a, t.b, t.c};
    const double edge = std::min({Length(t.a - t.b), Length(t.b - t.c), Length(t.c - t.a)});
    const double* own_flat = &flat[i * bins];
    Stencil nb;
    bool isolated = true;
    for (size_t n = 0; n < stencil[i].size(); ++n) {
      const Neighbour& x = stencil[i][n];
      if (n > 0 && x.cell >= 0 && spike[size_t(x.cell)]) continue;
      if (n > 0 && x.cell >= 0 && mean[size_t(x.cell)] > 0) isolated = false;
      nb.push_back(x);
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
    std::copy(node.begin(), node.end(), &est[i * kNodes * size_t(bins)]);
  }
  // The flux one captured ray brings, on average: what an empty leaf may hold (Assemble).
  double ratio_sum = 0;
  for (double m : mean) ratio_sum += m;
  const double quantum = rays > 0 ? ratio_sum / rays : 0.0;
  Assemble(tri, level, key_of, node_of, flat, spread, est, spike, quantum, own);
  if (!mueller_.empty()) MuellerNodes(tri, level, node_of, flat);
}

namespace {

// The Stokes x axis `x` carried to light along unit k: projected onto the plane normal to k
// (zero when x is along k).
Vec3 Transverse(const Vec3& x, const Vec3& k) {
  const Vec3 p = x - k * Dot(x, k);
  const double l = Length(p);
  return l > 1e-9 ? p / l : Vec3(0, 0, 0);
}

// The smooth frame field MuellerAt interpolates in: for light along unit d (the sample's surface
// frame), the lab's x turned by the smallest rotation taking the pole w0 (+z for reflected
// light, -z for transmitted) to d. Smooth everywhere but at -w0, which the flag's light never
// reaches; normal to d.
Vec3 FieldX(const Vec3& d, bool transmitted) {
  const Vec3 w = transmitted ? -d : d;  // the turn of +z to w, applied to x, is normal to w
  const double c = 1 + w.z;
  if (!(c > 1e-12)) return Vec3(1, 0, 0);
  return Normalize(Vec3(1 - w.x * w.x / c, -w.x * w.y / c, -w.x));
}

// m (16 per bin, `bins` bins) with its exiting light's frame turned by `angle` (FrameRotation's
// sense), times w, added to acc.
void AddTurnedOut(const double* m, double angle, double w, int bins, double* acc) {
  const double c = std::cos(2 * angle), s = std::sin(2 * angle);
  for (int b = 0; b < bins; ++b) {
    const double* mb = m + 16 * b;
    double* ab = acc + 16 * b;
    for (int j = 0; j < 4; ++j) {
      ab[j] += w * mb[j];
      ab[4 + j] += w * (c * mb[4 + j] + s * mb[8 + j]);
      ab[8 + j] += w * (-s * mb[4 + j] + c * mb[8 + j]);
      ab[12 + j] += w * mb[12 + j];
    }
  }
}

}  // namespace

// Issue 32: the Mueller BRDF continuous between cells. A record's matrices are its exits' sum,
// each in the Stokes frames of its own (wi, wo): the exiting frame's x is s = z x wo, which turns
// with wo across the cell, by the whole azimuth around the normal. A cell's matrix is taken as
// the one at its centre in the centre's frame, and turned from there into a smooth frame field
// (FieldX) -- one frame per direction, not per cell, so that neighbouring cells' matrices mean
// the same light. At each vertex of the leaves the mean Mueller BRDF (matrix over projected
// solid angle) of the cells meeting there is shared, in the field's frames. Inside a cell
// MuellerAt takes the linear map of R^3 that sends each vertex direction to its value (weights:
// v's coefficients on the vertices, [a b c]^-1 v), which two cells sharing an edge agree on
// along it (the arc spans one plane); a vertex of finer cells inside a coarser cell's edge takes
// that edge's map there (the midpoint (a + b) / |a + b| of an edge of ends a, b gets
// (V_a + V_b) / |a + b|, coarse edges first and recursively), so it is continuous across cells of
// any levels. The normalised matrix is that map over its M00, turned from the field's frame into
// the Stokes frames at the point: continuous wherever the field is. Every value is a positive
// combination of turned stored matrices (realizable when they are). Delta cells (a smooth top's
// mirror spike, an isolated record) keep their own matrix and are left out of their vertices'
// means.
void SampleIndex::MuellerNodes(const std::vector<Triangle>& tri, const std::vector<int>& level,
                               const std::vector<int32_t>& node_of,
                               const std::vector<double>& flat) {
  const size_t nb = size_t(bins_), n16 = 16 * nb;
  std::unordered_map<Bits, int32_t, BitsHash> id;
  std::vector<Vec3> pos;  // capture frame, the exact bits of the subdivision
  auto node = [&](const Vec3& p) {
    auto [it, added] = id.try_emplace(BitsOf(p), int32_t(pos.size()));
    if (added) pos.push_back(p);
    return it->second;
  };
  struct Leaf {
    int level;
    std::array<int32_t, 3> v;
  };
  std::vector<Leaf> leaves;
  for (size_t n = 0; n < nodes_.size(); ++n) {
    if (nodes_[n].child >= 0) continue;
    const Triangle& t = tri[n];
    leaves.push_back({level[n], {node(t.a), node(t.b), node(t.c)}});
  }
  node_mueller_.assign(pos.size() * n16, 0.0);
  std::vector<double> count(pos.size(), 0.0);
  cell_nodes_.assign(cells_.size(), {-1, -1, -1});
  // The records' cells (the empty leaves, after them, hold no matrices).
  const size_t records = std::min(node_of.size(), mueller_.size() / n16);
  std::vector<double> brdf(n16);
  for (size_t i = 0; i < records; ++i) {
    if (cells_[i].delta) continue;
    const Triangle& t = tri[size_t(node_of[i])];
    const std::array<int32_t, 3> v = {node(t.a), node(t.b), node(t.c)};
    cell_nodes_[i] = v;
    const Vec3 c = Normalize(own_.ApplyInverse(Normalize(t.a + t.b + t.c)));
    Vec3 xc, yc;
    StokesFrame(c, horizontal_, &xc, &yc);
    std::fill(brdf.begin(), brdf.end(), 0.0);
    AddTurnedOut(&mueller_[i * n16], FrameAngle(xc, FieldX(c, transmitted_), c), 1.0, bins_,
                 brdf.data());
    for (size_t b = 0; b < nb; ++b) {
      for (size_t k = 0; k < 16; ++k) brdf[16 * b + k] *= flat[i * nb + b];
    }
    for (int32_t n : v) {
      for (size_t k = 0; k < n16; ++k) node_mueller_[size_t(n) * n16 + k] += brdf[k];
      count[size_t(n)] += 1;
    }
  }
  // The empty leaves (no record, but point values: at most a captured ray's flux) take their
  // vertices' values too, so the polarization goes on as far as the power's point values do.
  for (size_t n = 0; n < nodes_.size(); ++n) {
    const int32_t cell = nodes_[n].cell;
    if (nodes_[n].child >= 0 || cell < int32_t(records) || size_t(cell) >= cells_.size()) continue;
    const Triangle& t = tri[n];
    cell_nodes_[size_t(cell)] = {node(t.a), node(t.b), node(t.c)};
  }
  for (size_t n = 0; n < count.size(); ++n) {
    if (count[n] > 1) {
      for (size_t k = 0; k < n16; ++k) node_mueller_[n * n16 + k] /= count[n];
    }
  }
  // Vertices of finer leaves inside a coarser leaf's edge: the edge's map, coarse leaves first
  // (a finer edge inside it is then derived again from the same values).
  std::vector<size_t> order(leaves.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return leaves[a].level < leaves[b].level; });
  std::function<void(int32_t, int32_t, int)> split = [&](int32_t a, int32_t b, int depth) {
    if (depth > kMaxLevel) return;
    const Vec3 sum = pos[size_t(a)] + pos[size_t(b)];
    auto it = id.find(BitsOf(Normalize(sum)));
    if (it == id.end()) return;
    const int32_t m = it->second;
    const double w = 1 / Length(sum);
    for (size_t k = 0; k < n16; ++k) {
      node_mueller_[size_t(m) * n16 + k] =
          w * (node_mueller_[size_t(a) * n16 + k] + node_mueller_[size_t(b) * n16 + k]);
    }
    split(a, m, depth + 1);
    split(m, b, depth + 1);
  };
  for (size_t k : order) {
    const Leaf& leaf = leaves[k];
    for (int e = 0; e < 3; ++e) split(leaf.v[size_t(e)], leaf.v[size_t((e + 1) % 3)], 0);
  }
}

bool SampleIndex::MuellerAt(int cell, const Vec3& v, const Rotation& r, const Vec3& x_in,
                            const Vec3& x_out, double* m) const {
  if (mueller_.empty() || size_t(cell) >= cell_nodes_.size()) return false;
  const double* own_m = NormalizedMueller(cell);  // null for an empty leaf
  const size_t nb = size_t(bins_), n16 = 16 * nb;
  // The sample's exiting direction and Stokes frame at v.
  const Vec3 d = Normalize(own_.ApplyInverse(v));
  Vec3 xd, yd;
  StokesFrame(d, horizontal_, &xd, &yd);
  const std::array<int32_t, 3>& nodes = cell_nodes_[size_t(cell)];
  std::fill(m, m + n16, 0.0);
  if (nodes[0] >= 0) {
    const std::array<double, 3> l = Barycentric(cells_[size_t(cell)].inv, v);
    for (int k = 0; k < 3; ++k) {
      const double* nv = &node_mueller_[size_t(nodes[size_t(k)]) * n16];
      for (size_t q = 0; q < n16; ++q) m[q] += l[size_t(k)] * nv[q];
    }
  }
  // The query's frames carried into the sample's surface frame by the lookup (own^-1 r), then
  // onto the sample's transverse planes.
  const Vec3 to_in = Transverse(own_.ApplyInverse(r.Apply(x_in)), k_in_);
  const Vec3 to_out = Transverse(own_.ApplyInverse(r.Apply(x_out)), d);
  const double a_in = Length(to_in) > 0 ? FrameAngle(x_in_, to_in, k_in_) : 0.0;
  const Vec3 field = FieldX(d, transmitted_);
  const Mueller r_in_inv = FrameRotation(-a_in);
  for (size_t b = 0; b < nb; ++b) {
    Mueller mb;
    const double m00 = m[16 * b];
    const Vec3* from = &field;
    if (m00 > 0) {
      for (size_t k = 0; k < 16; ++k) mb[k] = m[16 * b + k] / m00;
    } else if (own_m != nullptr) {  // a delta, or no light at the vertices: its own matrix
      std::copy(own_m + 16 * b, own_m + 16 * b + 16, mb.begin());
      from = &xd;
    } else {  // an empty leaf with no light at its vertices: nothing to say
      return false;
    }
    const double a_out = Length(to_out) > 0 ? FrameAngle(*from, to_out, d) : 0.0;
    mb = Multiply(FrameRotation(a_out), Multiply(mb, r_in_inv));
    std::copy(mb.begin(), mb.end(), m + 16 * b);
  }
  return true;
}

// Issue 26 item 1: f continuous (C0) over the whole sphere -- across cells of any levels, octant
// roots, the pole and the horizon -- while every cell keeps its flux and f stays positive.
//  - On a leaf, log f is a quadratic in the leaf's barycentric coordinates l that interpolates
//    log-values at its six nodes (vertices and edge midpoints), plus a bubble A l_a l_b l_c that
//    vanishes on its edges. The node values are shared: one per point of the sphere (found by
//    exact bits), so two leaves that meet along an edge agree on it. Where a leaf meets finer
//    ones along an edge, the finer side's nodes inside that edge are the coarse edge's quadratic
//    read at their places, so the fine side follows it (exactly at the nodes, and between them
//    but for the two cells' slightly different projections of the arc).
//  - In the log domain the quadratic needs no sign constraint, an exponential fall towards a
//    faint corner costs a coarse cell little flux (a quadratic in f cannot fall faster than its
//    corner values allow), and every flux is reached: the flux of exp(q + A b) grows from 0 to
//    infinity with A, so one A per cell and bin, found by Newton, conserves the cell's flux
//    exactly in the quadrature's measure.
//  - The shared values are the mean of the lit cells' estimates (each cell's fit, scaled to its
//    flux, read at its nodes; finer cells weigh more), floored far below the bin's peak.
//  - Empty leaves take the shared values too, their flux held to at most one captured ray's
//    (a zero there may be chance: the fine cells around a smooth top's mirror cell see no ray of
//    its body light), with no probability for Sample.
//  - So a constant BRDF stays constant (every estimate equals it, A = 0), and an isolated record
//    (a delta, no lit neighbour) or a spike stays flat, its cell average, inside its cell.
void SampleIndex::Assemble(const std::vector<Triangle>& tri, const std::vector<int>& level,
                           const std::vector<CellKey>& key_of, const std::vector<int32_t>& node_of,
                           const std::vector<double>& flat, const std::vector<double>& spread,
                           const std::vector<double>& est, const std::vector<char>& spike,
                           double quantum, const Rotation& own) {
  const size_t nb = size_t(bins_);
  // The nodes: every leaf's vertices and edge midpoints, by exact bits.
  std::unordered_map<Bits, int, BitsHash> node_id;
  std::vector<Vec3> npos;
  std::vector<char> is_vertex;
  auto node = [&](const Vec3& p) {
    auto [it, added] = node_id.try_emplace(BitsOf(p), int(npos.size()));
    if (added) {
      npos.push_back(p);
      is_vertex.push_back(0);
    }
    return it->second;
  };
  struct Edge {
    int a, b, mid, level;
    int root = -1;  // the coarsest leaf edge this one lies in, or -1: itself
    bool swept = false;
  };
  std::unordered_map<uint64_t, int> edge_id;
  std::vector<Edge> edges;
  auto edge = [&](int a, int b, int lvl) {
    const uint64_t key = (uint64_t(uint32_t(std::min(a, b))) << 32) | uint32_t(std::max(a, b));
    auto [it, added] = edge_id.try_emplace(key, int(edges.size()));
    if (added) {
      const int mid = node(Normalize(npos[size_t(a)] + npos[size_t(b)]));
      edges.push_back({a, b, mid, lvl});
    } else {
      edges[size_t(it->second)].level = std::min(edges[size_t(it->second)].level, lvl);
    }
    return it->second;
  };
  struct LeafInfo {
    int32_t node;
    int cell;  // record, or -1
    int v[3], m[3], e[3];
  };
  std::vector<LeafInfo> leaves;
  for (size_t n = 0; n < nodes_.size(); ++n) {
    if (nodes_[n].child >= 0) continue;
    LeafInfo leaf{int32_t(n), nodes_[n].cell, {}, {}, {}};
    const Triangle& t = tri[n];
    leaf.v[0] = node(t.a), leaf.v[1] = node(t.b), leaf.v[2] = node(t.c);
    for (int k = 0; k < 3; ++k) is_vertex[size_t(leaf.v[k])] = 1;
    for (int k = 0; k < 3; ++k) {
      leaf.e[k] = edge(leaf.v[k], leaf.v[(k + 1) % 3], level[n]);
      leaf.m[k] = edges[size_t(leaf.e[k])].mid;
    }
    leaves.push_back(leaf);
  }
  // Isolated records: no other lit leaf shares a vertex with it (a delta on black, like a smooth
  // pane's pole cell).
  std::vector<double> cell_mean(cells_.size(), 0.0);
  for (size_t i = 0; i < cells_.size(); ++i) {
    for (size_t b = 0; b < nb; ++b) cell_mean[i] += std::max(0.0, flat[i * nb + b]) / double(nb);
  }
  std::vector<char> isolated(cells_.size(), 0);
  {
    std::vector<int> lit_at(npos.size(), 0);
    for (const LeafInfo& leaf : leaves) {
      if (leaf.cell < 0 || !(cell_mean[size_t(leaf.cell)] > 0)) continue;
      for (int j = 0; j < 3; ++j) ++lit_at[size_t(leaf.v[j])];
    }
    for (const LeafInfo& leaf : leaves) {
      if (leaf.cell < 0 || !(cell_mean[size_t(leaf.cell)] > 0)) continue;
      bool near = false;
      for (int j = 0; j < 3; ++j) near |= lit_at[size_t(leaf.v[j])] > 1;
      isolated[size_t(leaf.cell)] = !near;
    }
  }
  // Which node values are free and which are read off a coarser edge: edges coarse to fine; a
  // leaf edge in no coarser one (a root) has a free midpoint; an edge whose midpoint is a vertex
  // (of finer leaves across it) is split there, and its halves' midpoints -- nodes of the finer
  // leaves, or split again in turn -- are the root's quadratic, Lagrange on its three nodes at
  // the point's parameter along the root's arc.
  std::vector<Combo> combo(npos.size());
  std::vector<char> derived(npos.size(), 0);
  int unknowns = 0;
  auto ensure = [&](int n) {
    if (size_t(n) >= combo.size()) {
      combo.resize(npos.size());
      derived.resize(npos.size(), 0);
    }
  };
  auto free_of = [&](int n) -> const Combo& {
    ensure(n);
    if (combo[size_t(n)].empty() && !derived[size_t(n)]) combo[size_t(n)] = {{unknowns++, 1.0}};
    return combo[size_t(n)];
  };
  std::vector<std::vector<int>> by_level(kMaxLevel + 2);
  for (size_t e = 0; e < edges.size(); ++e) {
    by_level[size_t(std::min(edges[e].level, kMaxLevel))].push_back(int(e));
  }
  for (int lvl = 0; lvl <= kMaxLevel; ++lvl) {
    for (size_t i = 0; i < by_level[size_t(lvl)].size(); ++i) {
      const int id = by_level[size_t(lvl)][i];
      if (edges[size_t(id)].swept) continue;
      edges[size_t(id)].swept = true;
      const Edge e = edges[size_t(id)];
      const int root = e.root < 0 ? id : e.root;
      if (e.root < 0) free_of(e.mid);
      if (!is_vertex[size_t(e.mid)]) continue;
      const Edge r = edges[size_t(root)];
      const Vec3 ra = npos[size_t(r.a)], rb = npos[size_t(r.b)], n = Cross(ra, rb);
      for (const auto& [x, y] : {std::pair{e.a, e.mid}, std::pair{e.mid, e.b}}) {
        const int h = edge(x, y, lvl + 1);
        edges[size_t(h)].root = root;
        const int hm = edges[size_t(h)].mid;
        ensure(hm);
        // p = alpha ra + beta rb on the root's arc; t = beta / (alpha + beta).
        const Vec3 p = npos[size_t(hm)];
        const double alpha = Dot(Cross(p, rb), n), beta = Dot(Cross(ra, p), n);
        const double t = beta / (alpha + beta);
        const Combo ca = free_of(r.a), cm = free_of(r.mid), cb = free_of(r.b);
        combo[size_t(hm)] = Mix(
            {{&ca, 2 * (t - 0.5) * (t - 1)}, {&cm, -4 * t * (t - 1)}, {&cb, 2 * t * (t - 0.5)}});
        derived[size_t(hm)] = 1;
        if (lvl + 1 <= kMaxLevel) by_level[size_t(lvl + 1)].push_back(h);
      }
    }
  }
  for (size_t n = 0; n < npos.size(); ++n) free_of(int(n));
  // Each leaf's cell clipped to the own hemisphere, and the integrals of the quadratic basis
  // (for the estimates' scale).
  struct LeafData {
    std::array<double, kCoefs> integral{};
    double sum = 0;
    std::array<Vec3, 3> inv;
    SphericalPolygon clipped;
  };
  std::vector<LeafData> data(leaves.size());
  for (size_t k = 0; k < leaves.size(); ++k) {
    const LeafInfo& leaf = leaves[k];
    LeafData& d = data[k];
    const Triangle& t = tri[size_t(leaf.node)];
    if (leaf.cell >= 0) {
      d.inv = cells_[size_t(leaf.cell)].inv;
      d.clipped = cells_[size_t(leaf.cell)].clipped;
    } else {
      const double det = Dot(t.a, Cross(t.b, t.c));
      d.inv = {Cross(t.b, t.c) / det, Cross(t.c, t.a) / det, Cross(t.a, t.b) / det};
      const Triangle st{own.ApplyInverse(t.a), own.ApplyInverse(t.b), own.ApplyInverse(t.c)};
      d.clipped = ClipToHemisphere(st, !transmitted_);
      for (int q = 0; q < d.clipped.n; ++q) d.clipped.v[q] = own.Apply(d.clipped.v[q]);
    }
    const int levels = std::clamp(kQuadratureDepth - level[size_t(leaf.node)], 1, 6);
    d.sum = BasisIntegrals(d.clipped, d.inv, levels, own_z_, &d.integral);
  }
  // The estimates: per free node the weighted mean of the lit, fitted cells' values there (their
  // fit, scaled per bin to hold the cell's flux: a fit to cell averages undershoots a peak).
  std::vector<double> value(size_t(unknowns) * nb, 0.0);
  std::vector<double> count(size_t(unknowns), 0.0);
  std::vector<double> peak(nb, 0.0);
  std::vector<double> scaled(kNodes * nb);
  for (size_t k = 0; k < leaves.size(); ++k) {
    const LeafInfo& leaf = leaves[k];
    if (leaf.cell < 0 || isolated[size_t(leaf.cell)] || spike[size_t(leaf.cell)] ||
        !(data[k].sum > 0)) {
      continue;
    }
    const double* nv = &est[size_t(leaf.cell) * kNodes * nb];
    const double* own_flat = &flat[size_t(leaf.cell) * nb];
    bool lit = false;
    for (size_t b = 0; b < nb; ++b) {
      // The fit's integral: f = sum_j F_j l_j^2 + sum_e (4 F_e - F_a - F_b) l_a l_b.
      double q = 0;
      for (int j = 0; j < 3; ++j) q += nv[j * nb + b] * data[k].integral[j];
      for (int e = 0; e < 3; ++e) {
        q += (4 * nv[(3 + e) * nb + b] - nv[e * nb + b] - nv[((e + 1) % 3) * nb + b]) *
             data[k].integral[3 + e];
      }
      const double scale = q > 0 && own_flat[b] > 0 ? own_flat[b] * data[k].sum / q : 0.0;
      for (int j = 0; j < kNodes; ++j) scaled[j * nb + b] = nv[j * nb + b] * scale;
      lit |= own_flat[b] > 0;
      peak[b] = std::max(peak[b], own_flat[b]);
    }
    if (!lit) continue;
    // A finer cell knows a shared node better than a coarse one extrapolating to its corner.
    const double w = std::ldexp(1.0, 2 * level[size_t(leaf.node)]);
    for (int j = 0; j < kNodes; ++j) {
      const int n = j < 3 ? leaf.v[j] : leaf.m[j - 3];
      if (derived[size_t(n)]) continue;  // read off a coarser edge
      const size_t u = size_t(combo[size_t(n)][0].unknown);
      for (size_t b = 0; b < nb; ++b) value[u * nb + b] += w * scaled[j * nb + b];
      count[u] += w;
    }
  }
  // Log-values, floored far below the bin's peak (a node no lit cell estimates is dark).
  for (size_t b = 0; b < nb; ++b) peak[b] = std::log(peak[b] > 0 ? peak[b] * kLogFloor : 1e-300);
  for (size_t u = 0; u < size_t(unknowns); ++u) {
    for (size_t b = 0; b < nb; ++b) {
      const double x = count[u] > 0 ? value[u * nb + b] / count[u] : 0.0;
      value[u * nb + b] = x > 0 ? std::max(std::log(x), peak[b]) : peak[b];
    }
  }
  // No edge's quadratic may rise more than kOvershoot above its three values: next to a dark
  // node a plateau's quadratic in log f would (through 0, 0, -20 it peaks at +2.5, 12x the
  // plateau), so the free midpoint of such a root edge is lowered (bisection) towards the
  // largest value that keeps it monotone, (3 hi + lo) / 4. Derived nodes follow their roots.
  auto overshoot = [](double a, double m, double b) {
    const double curv = a - 2 * m + b;  // q'' / 4
    if (!(curv < 0)) return 0.0;
    const double t = (3 * a - 4 * m + b) / (4 * curv);
    if (!(t > 0 && t < 1)) return 0.0;
    const double q = a * 2 * (t - 0.5) * (t - 1) - m * 4 * t * (t - 1) + b * 2 * t * (t - 0.5);
    return q - std::max({a, m, b});
  };
  for (const Edge& e : edges) {
    if (e.root >= 0 || derived[size_t(e.mid)]) continue;
    const Combo& cm = combo[size_t(e.mid)];
    if (cm.size() != 1) continue;
    const size_t u = size_t(cm[0].unknown);
    for (size_t b = 0; b < nb; ++b) {
      double x = 0, y = 0;
      for (const Term& t : combo[size_t(e.a)]) x += t.weight * value[size_t(t.unknown) * nb + b];
      for (const Term& t : combo[size_t(e.b)]) y += t.weight * value[size_t(t.unknown) * nb + b];
      double& m = value[u * nb + b];
      if (!(overshoot(x, m, y) > kOvershoot)) continue;
      double lo = (3 * std::max(x, y) + std::min(x, y)) / 4, hi = m;
      for (int it = 0; it < 40; ++it) {
        const double mid = 0.5 * (lo + hi);
        (overshoot(x, mid, y) > kOvershoot ? hi : lo) = mid;
      }
      m = lo;
    }
  }
  auto combo_value = [&](const Combo& c, size_t b) {
    double x = 0;
    for (const Term& t : c) x += t.weight * value[size_t(t.unknown) * nb + b];
    return x;
  };
  auto estimated = [&](int n) {
    for (const Term& t : combo[size_t(n)]) {
      if (count[size_t(t.unknown)] > 0) return true;
    }
    return false;
  };
  // Empty leaves the own hemisphere sees, next to a node some lit cell estimates, become cells
  // of their own, with no record and no probability (elsewhere f stays exactly 0).
  for (size_t k = 0; k < leaves.size(); ++k) {
    if (leaves[k].cell >= 0 || !(data[k].sum > 0)) continue;
    bool near = false;
    for (int j = 0; j < 3; ++j) near |= estimated(leaves[k].v[j]) || estimated(leaves[k].m[j]);
    if (!near) continue;
    const int32_t n = leaves[k].node;
    nodes_[size_t(n)].cell = int32_t(cells_.size());
    Cell& c = cells_.emplace_back();
    c.key = key_of[size_t(n)];
    c.inv = data[k].inv;
    c.clipped = data[k].clipped;
    c.omega = PolygonSolidAngle(c.clipped);
  }
  // The coefficients (query_index.h): log f = sum_j G_j l_j^2 + sum_e (4 G_e - G_a - G_b) l_a l_b
  // + A l_a l_b l_c, A per bin from the cell's flux.
  coef_.assign(cells_.size() * kCoefs * nb, 0.0);
  struct Point {
    std::array<double, kCoefs> basis;
    double w;
  };
  std::vector<Point> pts;
  std::vector<double> p;
  for (size_t k = 0; k < leaves.size(); ++k) {
    const LeafInfo& leaf = leaves[k];
    const int32_t cell = nodes_[size_t(leaf.node)].cell;
    if (cell < 0) continue;
    Cell& c = cells_[size_t(cell)];
    c.coef = size_t(cell) * kCoefs * nb;
    double* g = &coef_[c.coef];
    const LeafData& d = data[k];
    const bool record = leaf.cell >= 0;
    if (record && (isolated[size_t(cell)] || spike[size_t(cell)] || !(d.sum > 0))) {
      c.delta = isolated[size_t(cell)] || spike[size_t(cell)];
      has_deltas_ |= c.delta;
      // Flat: log F (l_a + l_b + l_c)^2.
      for (size_t b = 0; b < nb; ++b) {
        const double x = flat[size_t(cell) * nb + b];
        const double lf = x > 0 ? std::log(x) : kLogZero;
        for (int j = 0; j < 3; ++j) g[j * nb + b] = lf;
        for (int j = 3; j < kNodes; ++j) g[j * nb + b] = 2 * lf;
      }
      continue;
    }
    for (size_t b = 0; b < nb; ++b) {
      double gv[3], gm[3];
      for (int j = 0; j < 3; ++j) gv[j] = combo_value(combo[size_t(leaf.v[j])], b);
      for (int j = 0; j < 3; ++j) gm[j] = combo_value(combo[size_t(leaf.m[j])], b);
      for (int j = 0; j < 3; ++j) g[j * nb + b] = gv[j];
      for (int e = 0; e < 3; ++e) g[(3 + e) * nb + b] = 4 * gm[e] - gv[e] - gv[(e + 1) % 3];
    }
    // The flux: the quadrature's points, then per bin Newton on log S(A) = log T, S(A) the
    // integral of exp(q + A l_a l_b l_c) |cos|; log S is convex in A. The quadrature adapts: a
    // triangle is split while log f spans more than kFluxSpread over it in some bin (the
    // seven-point rule then holds exp to ~1e-4) and it is within kFluxNegligible of the cell's
    // largest value; then again with the bubbles found, if they change the spans.
    std::vector<double> top(nb);  // the cell's largest log f per bin, from its nodes
    for (size_t b = 0; b < nb; ++b) {
      double hi = std::max({g[b], g[nb + b], g[2 * nb + b]});
      for (int e = 0; e < 3; ++e) {
        hi = std::max(hi, 0.25 * (g[(3 + e) * nb + b] + g[e * nb + b] + g[((e + 1) % 3) * nb + b]));
      }
      top[b] = hi;
    }
    // In the leaf's barycentric coordinates l the point value is exactly exp(polynomial), the
    // horizon is a straight line and the solid angle is |det[a b c]| / |x|^3 dl_a dl_b with
    // x = l_a a + l_b b + l_c c: the rule runs on flat triangles of l, so only f's own spread
    // limits it.
    const Triangle& lt = tri[size_t(leaf.node)];
    const double det = std::abs(Dot(lt.a, Cross(lt.b, lt.c)));
    using L = std::array<double, 3>;
    auto lbasis = [](const L& l) {
      return std::array<double, kCoefs>{l[0] * l[0], l[1] * l[1], l[2] * l[2],       l[0] * l[1],
                                        l[1] * l[2], l[2] * l[0], l[0] * l[1] * l[2]};
    };
    auto exponent = [&](const std::array<double, kCoefs>& q, size_t b) {
      double x = 0;
      for (int j = 0; j < kCoefs; ++j) x += q[j] * g[j * nb + b];
      return x;
    };
    auto mid = [](const L& u, const L& v) {
      return L{0.5 * (u[0] + v[0]), 0.5 * (u[1] + v[1]), 0.5 * (u[2] + v[2])};
    };
    auto emit = [&](const L& l, double w) {
      const Vec3 x = lt.a * l[0] + lt.b * l[1] + lt.c * l[2];
      const double r = Length(x);
      pts.push_back({lbasis(l), w * det * std::abs(Dot(own_z_, x)) / (r * r * r * r)});
    };
    std::function<void(const L&, const L&, const L&, int)> adapt = [&](const L& u, const L& v,
                                                                       const L& w, int depth) {
      const std::array<L, 7> at = {
          u,
          v,
          w,
          mid(u, v),
          mid(v, w),
          mid(w, u),
          {(u[0] + v[0] + w[0]) / 3, (u[1] + v[1] + w[1]) / 3, (u[2] + v[2] + w[2]) / 3}};
      // Half |det| of its barycentric coordinates; the whole leaf's is 1/2.
      const double area =
          0.5 * std::abs(u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
                         u[2] * (v[0] * w[1] - v[1] * w[0]));
      if (depth < kFluxQuadratureMaxLevels) {
        std::array<std::array<double, kCoefs>, 7> q;
        for (int i = 0; i < 7; ++i) q[size_t(i)] = lbasis(at[size_t(i)]);
        bool split = level[size_t(leaf.node)] + depth < kFluxMinLevel;
        for (size_t b = 0; b < nb && !split; ++b) {
          double lo = std::numeric_limits<double>::infinity(), hi = -lo;
          for (int i = 0; i < 7; ++i) {
            const double x = exponent(q[size_t(i)], b);
            lo = std::min(lo, x), hi = std::max(hi, x);
          }
          split = hi - lo > kFluxSpread && 2 * area * std::exp(hi - top[b]) > kFluxNegligible;
        }
        if (split) {
          adapt(u, at[3], at[5], depth + 1);
          adapt(at[3], v, at[4], depth + 1);
          adapt(at[5], at[4], w, depth + 1);
          adapt(at[4], at[5], at[3], depth + 1);
          return;
        }
      }
      for (const CubaturePoint& r : kDunavant8) {
        emit({r.l[0] * u[0] + r.l[1] * v[0] + r.l[2] * w[0],
              r.l[0] * u[1] + r.l[1] * v[1] + r.l[2] * w[1],
              r.l[0] * u[2] + r.l[1] * v[2] + r.l[2] * w[2]},
             area * r.w);
      }
    };
    std::array<L, 4> poly;  // SphericalPolygon holds at most four corners
    for (int t = 0; t < d.clipped.n; ++t) {
      // The clipped polygon's corners in l (each a direction: l = inv v / sum).
      const Vec3& v = d.clipped.v[t];
      L l = {Dot(d.inv[0], v), Dot(d.inv[1], v), Dot(d.inv[2], v)};
      const double sum = l[0] + l[1] + l[2];
      for (double& x : l) x /= sum;
      poly[size_t(t)] = l;
    }
    for (int round = 0; round < 2; ++round) {
      pts.clear();
      for (int t = 1; t + 1 < d.clipped.n; ++t)
        adapt(poly[0], poly[size_t(t)], poly[size_t(t + 1)], 0);
      double measure = 0;
      for (const Point& x : pts) measure += x.w;
      if (!(measure > 0)) break;
      p.resize(pts.size());
      bool changed = false;
      for (size_t b = 0; b < nb; ++b) {
        double hi = -std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < pts.size(); ++i) {
          double x = 0;
          for (int j = 0; j < kNodes; ++j) x += pts[i].basis[j] * g[j * nb + b];
          p[i] = x;
          hi = std::max(hi, x);
        }
        // S(A) / e^hi and S'(A) / e^hi.
        auto integral = [&](double a, double* slope) {
          double s = 0, ds = 0;
          for (size_t i = 0; i < pts.size(); ++i) {
            const double e = pts[i].w * std::exp(p[i] - hi + a * pts[i].basis[6]);
            s += e;
            ds += e * pts[i].basis[6];
          }
          *slope = ds;
          return s;
        };
        double slope = 0;
        const double s0 = integral(0, &slope);
        double target;  // log of the flux to hold, relative to e^hi
        if (record) {
          // The cell's flux, less what of its difference from the shared values is noise: the
          // bubble makes up (T - S0) max(0, 1 - sigma^2 / (T - S0)^2) (James-Stein's positive
          // part), so a cell a few rays short or over does not dent f (issue 26: at 4 x 10^4 rays
          // such cells stepped f by 9-12% per 0.1 degree), while a significant difference -- a
          // lobe a coarse fit misses -- is held in full.
          const double x = std::max(0.0, flat[size_t(cell) * nb + b]) * measure;
          const double s0_abs = s0 * std::exp(hi);
          const double sigma = spread[size_t(cell) * nb + b] * measure;
          const double diff = x - s0_abs;
          const double keep = diff != 0 ? std::max(0.0, 1 - sigma * sigma / (diff * diff)) : 1.0;
          const double want = s0_abs + keep * diff;
          target = want > 0 ? std::log(want) - hi : -std::numeric_limits<double>::infinity();
        } else {
          // An empty leaf where the shared values would have brought kDarkRays rays or more is
          // dark (no ray there has a chance below e^-kDarkRays): it holds one captured ray's
          // flux at most. Elsewhere its zero may be chance -- the fine cells around a smooth
          // top's mirror cell see no ray of its body light, a grazing cell of a few expected
          // rays none -- and it keeps the shared values' shape.
          const double expected = quantum > 0 ? s0 * std::exp(hi) / quantum : 0.0;
          target = expected >= kDarkRays ? std::log(quantum) - hi : std::log(s0);
        }
        double a = round == 0 ? 0.0 : g[kNodes * nb + b];
        if (!(target > -std::numeric_limits<double>::infinity())) {
          a = -kMaxBubble;
        } else {
          double sl = 0, s = round == 0 ? s0 : integral(a, &sl);
          if (round != 0) slope = sl;
          for (int it = 0; it < 60; ++it) {
            const double h = std::log(s) - target;
            if (std::abs(h) < 1e-12 || !(slope > 0)) break;
            a = std::clamp(a - h * s / slope, -kMaxBubble, kMaxBubble);
            s = integral(a, &slope);
            if (std::abs(a) == kMaxBubble) break;
          }
        }
        g[kNodes * nb + b] = a;
        // The cell's largest value with the bubble; a dark bin's bubble only drives f to 0 inside.
        if (std::abs(a) < kMaxBubble) {
          const double with = std::max(top[b], exponent(lbasis({1.0 / 3, 1.0 / 3, 1.0 / 3}), b));
          changed |= std::abs(a) / 27 > kFluxSpread || with > top[b];
          top[b] = with;
        }
      }
      if (!changed) break;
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
  const double q[kCoefs] = {l[0] * l[0], l[1] * l[1], l[2] * l[2],       l[0] * l[1],
                            l[1] * l[2], l[2] * l[0], l[0] * l[1] * l[2]};
  const double* g = &coef_[c.coef];
  const size_t n = size_t(bins_);
  double sum = 0;
  for (size_t b = 0; b < n; ++b) {
    const double f =
        std::exp(q[0] * g[b] + q[1] * g[n + b] + q[2] * g[2 * n + b] + q[3] * g[3 * n + b] +
                 q[4] * g[4 * n + b] + q[5] * g[5 * n + b] + q[6] * g[6 * n + b]);
    sum += f;
    acc[b] += w * f;
  }
  return sum;
}

double SampleIndex::Density(const Vec3& v, int deltas) const {
  if (!OnOwnSide(v)) return 0.0;
  const int c = Find(v);
  if (c < 0 || !(cells_[c].probability > 0)) return 0.0;
  if (deltas != 0 && cells_[c].delta != (deltas == 1)) return 0.0;
  return cells_[c].probability / cells_[c].omega;
}

Vec3 SampleIndex::Draw(double u0, double u1, double u2, bool* delta) const {
  const size_t i = std::min<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), u0) - cdf_.begin(),
                                    cdf_.size() - 1);
  const Cell& c = cells_[i];
  if (delta != nullptr) *delta = c.delta;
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

double SampleIndex::LobeCoreRadius() const {
  auto centre = [](const SphericalPolygon& p) {
    Vec3 m{0, 0, 0};
    for (int k = 0; k < p.n; ++k) m = m + p.v[size_t(k)];
    const double l = Length(m);
    return l > 0 ? m / l : m;
  };
  // Cell-average BRDF up to a common factor: probability over projected solid angle.
  std::vector<double> f(cells_.size(), 0.0);
  int peak = -1;
  for (size_t i = 0; i < cells_.size(); ++i) {
    const Cell& c = cells_[i];
    if (c.delta || !(c.probability > 0) || !(c.omega > 0) || c.clipped.n < 3) continue;
    const double z = std::max(std::abs(OwnZ(centre(c.clipped))), 0.05);
    f[i] = c.probability / (c.omega * z);
    if (peak < 0 || f[i] > f[size_t(peak)]) peak = int(i);
  }
  if (peak < 0) return 0.0;
  const Vec3 at = centre(cells_[size_t(peak)].clipped);
  double radius = 0;
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (!(f[i] >= 0.3 * f[size_t(peak)])) continue;
    radius = std::max(radius, std::acos(std::clamp(Dot(at, centre(cells_[i].clipped)), -1.0, 1.0)));
  }
  return radius;
}

}  // namespace gonio::storage::internal
