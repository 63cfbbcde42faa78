#include "inclusions.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "fields.h"
#include "gonio/proto/material_io.h"

namespace gonio::worker {
namespace {

constexpr int kMaxAttempts = 4000;  // redraws of one inclusion before placement gives up

struct Box {  // an oriented box: centre, unit axes, half extents along them
  Vec3 c, axis[3];
  double half[3];
};

Box BoxOf(const PlateletInclusion& p, double grow) {
  Box b;
  const double zc = 0.5 * (p.z[0] + p.z[3]);
  b.c = p.center + p.n * zc;
  b.axis[0] = p.u;
  b.axis[1] = p.v;
  b.axis[2] = p.n;
  b.half[0] = p.half_width + grow;
  b.half[1] = p.half_width + grow;
  b.half[2] = 0.5 * (p.z[3] - p.z[0]) + grow;
  return b;
}

// World-axis half extents of an oriented box.
Vec3 BoxExtent(const Box& b) {
  double e[3];
  for (int k = 0; k < 3; ++k) {
    e[k] = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double comp = k == 0 ? b.axis[a].x : k == 1 ? b.axis[a].y : b.axis[a].z;
      e[k] += b.half[a] * std::abs(comp);
    }
  }
  return {e[0], e[1], e[2]};
}

double Comp(const Vec3& v, int k) { return k == 0 ? v.x : k == 1 ? v.y : v.z; }

// Separating-axis test of two oriented boxes whose centres differ by `t` (B - A): 15 axes
// (Gottschalk et al. 1996). True when they overlap.
bool BoxesOverlap(const Box& a, const Box& b, const Vec3& t) {
  double r[3][3], ar[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r[i][j] = Dot(a.axis[i], b.axis[j]);
      ar[i][j] = std::abs(r[i][j]) + 1e-12;
    }
  }
  const double ta[3] = {Dot(t, a.axis[0]), Dot(t, a.axis[1]), Dot(t, a.axis[2])};
  for (int i = 0; i < 3; ++i) {
    const double rb = b.half[0] * ar[i][0] + b.half[1] * ar[i][1] + b.half[2] * ar[i][2];
    if (std::abs(ta[i]) > a.half[i] + rb) return false;
  }
  for (int j = 0; j < 3; ++j) {
    const double ra = a.half[0] * ar[0][j] + a.half[1] * ar[1][j] + a.half[2] * ar[2][j];
    const double tb = ta[0] * r[0][j] + ta[1] * r[1][j] + ta[2] * r[2][j];
    if (std::abs(tb) > ra + b.half[j]) return false;
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = a.half[i1] * ar[i2][j] + a.half[i2] * ar[i1][j];
      const double rb = b.half[j1] * ar[i][j2] + b.half[j2] * ar[i][j1];
      const double d = std::abs(ta[i2] * r[i1][j] - ta[i1] * r[i2][j]);
      if (d > ra + rb) return false;
    }
  }
  return true;
}

// Distance from point `q` (relative to the box centre) to an oriented box; 0 inside.
double DistanceToBox(const Box& b, const Vec3& q) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double x = std::abs(Dot(q, b.axis[a])) - b.half[a];
    if (x > 0) d2 += x * x;
  }
  return std::sqrt(d2);
}

// Inclusions placed so far, in a uniform grid of buckets over the tile (periodic in x and y) for
// the overlap queries. Every entry is a bounding sphere plus its exact shape.
class Occupancy {
 public:
  Occupancy(double tile, bool periodic, double z_lo, double z_hi, double cell)
      : tile_(tile), periodic_(periodic), z_lo_(z_lo) {
    nxy_ = std::clamp(static_cast<int>(tile / cell), 1, 512);
    nz_ = std::clamp(static_cast<int>((z_hi - z_lo) / cell) + 1, 1, 512);
    cell_xy_ = tile / nxy_;
    cell_z_ = std::max(cell, (z_hi - z_lo) / nz_ + 1e-9);
    buckets_.resize(static_cast<size_t>(nxy_) * nxy_ * nz_);
  }

  // Displacement from a to b, by the minimum image in x and y when periodic.
  Vec3 Delta(const Vec3& a, const Vec3& b) const {
    Vec3 d = b - a;
    if (periodic_) {
      d.x -= tile_ * std::round(d.x / tile_);
      d.y -= tile_ * std::round(d.y / tile_);
    }
    return d;
  }

  // True when a candidate (bounding sphere `c`, `radius`) overlaps an entry, judged by `exact`
  // for entries whose bounding spheres come within the clearance.
  template <typename Exact>
  bool Overlaps(const Vec3& c, double radius, Exact exact) const {
    const double reach = radius + max_radius_ + kInclusionGapUm;
    const int rx = static_cast<int>(std::ceil(reach / cell_xy_));
    const int rz = static_cast<int>(std::ceil(reach / cell_z_));
    const int cx = CellXY(c.x), cy = CellXY(c.y), cz = CellZ(c.z);
    // Cells to visit along x and y: every one within reach, each once.
    int gx0, gx1, gy0, gy1;
    Range(cx, rx, &gx0, &gx1);
    Range(cy, rx, &gy0, &gy1);
    for (int ix = gx0; ix <= gx1; ++ix) {
      const int gx = Wrap(ix);
      for (int iy = gy0; iy <= gy1; ++iy) {
        const int gy = Wrap(iy);
        for (int gz = std::max(0, cz - rz); gz <= std::min(nz_ - 1, cz + rz); ++gz) {
          for (int e : buckets_[Bucket(gx, gy, gz)]) {
            const Entry& en = entries_[e];
            const Vec3 d = Delta(c, en.c);
            if (Length(d) < radius + en.radius + kInclusionGapUm && exact(en.kind, en.index, d)) {
              return true;
            }
          }
        }
      }
    }
    return false;
  }

  void Add(const Vec3& c, double radius, int kind, int index) {
    entries_.push_back({c, radius, kind, index});
    buckets_[Bucket(CellXY(c.x), CellXY(c.y), CellZ(c.z))].push_back(
        static_cast<int>(entries_.size()) - 1);
    max_radius_ = std::max(max_radius_, radius);
  }

 private:
  struct Entry {
    Vec3 c;
    double radius;
    int kind, index;
  };
  int CellXY(double x) const {
    const double u = periodic_ ? x - tile_ * std::floor(x / tile_) : x;
    return std::clamp(static_cast<int>(u / cell_xy_), 0, nxy_ - 1);
  }
  int CellZ(double z) const {
    return std::clamp(static_cast<int>((z - z_lo_) / cell_z_), 0, nz_ - 1);
  }
  int Wrap(int g) const { return ((g % nxy_) + nxy_) % nxy_; }
  void Range(int c, int r, int* lo, int* hi) const {
    if (2 * r + 1 >= nxy_) {
      *lo = 0, *hi = nxy_ - 1;
    } else if (periodic_) {
      *lo = c - r, *hi = c + r;
    } else {
      *lo = std::max(0, c - r), *hi = std::min(nxy_ - 1, c + r);
    }
  }
  size_t Bucket(int gx, int gy, int gz) const {
    return (static_cast<size_t>(gz) * nxy_ + gy) * nxy_ + gx;
  }

  double tile_;
  bool periodic_;
  double z_lo_;
  int nxy_ = 1, nz_ = 1;
  double cell_xy_ = 1.0, cell_z_ = 1.0;
  double max_radius_ = 0.0;
  std::vector<std::vector<int>> buckets_;
  std::vector<Entry> entries_;
};

constexpr int kSphere = 0, kPlatelet = 1;

}  // namespace

double LayerBounds::TopMin(double x0, double x1, double y0, double y1) const {
  return z_top + (top ? top->MinOver(x0, x1, y0, y1) : 0.0);
}
double LayerBounds::BottomMax(double x0, double x1, double y0, double y1) const {
  return z_bottom + (bottom ? bottom->MaxOver(x0, x1, y0, y1) : 0.0);
}

namespace {

// Whether [z_lo, z_hi] over the rectangle stays clear of the layer's boundaries: the global
// extremes of a rough field settle most candidates without scanning its grid.
bool InsideLayer(const LayerBounds& l, double z_lo, double z_hi, double x0, double x1, double y0,
                 double y1) {
  const double top_low = l.z_top + (l.top ? l.top->min() : 0.0);
  const double bottom_high = l.z_bottom + (l.bottom ? l.bottom->max() : 0.0);
  if (z_hi >= l.z_top + (l.top ? l.top->max() : 0.0)) return false;
  if (z_lo <= l.z_bottom + (l.bottom ? l.bottom->min() : 0.0)) return false;
  if (z_hi >= top_low && z_hi >= l.TopMin(x0, x1, y0, y1)) return false;
  if (z_lo <= bottom_high && z_lo <= l.BottomMax(x0, x1, y0, y1)) return false;
  return true;
}

}  // namespace

absl::StatusOr<std::vector<SphereInclusion>> PlaceSpheres(const proto::PigmentSpheres& spec,
                                                          const LayerBounds& layer, double tile_um,
                                                          bool periodic, const std::string& field) {
  Rng rng(MixSeed(spec.seed() == 0 ? 0x5eed5eedULL : spec.seed(), 0x243f6a8885a308d3ULL));
  const double d0 = spec.diameter_um(), spread = spec.diameter_spread();
  auto draw_diameter = [&] { return d0 * std::max(0.2, 1.0 + spread * rng.Gaussian()); };
  std::vector<double> diameters;
  if (spec.amount_case() == proto::PigmentSpheres::kCount) {
    for (uint32_t i = 0; i < spec.count(); ++i) diameters.push_back(draw_diameter());
  } else {
    const double target =
        spec.volume_fraction() * tile_um * tile_um * (layer.z_top - layer.z_bottom);
    double volume = 0.0;
    while (volume < target) {
      const double d = draw_diameter();
      // Stop at the count that lands nearest the target volume.
      const double v = kPi / 6.0 * d * d * d;
      if (volume + 0.5 * v > target) break;
      diameters.push_back(d);
      volume += v;
    }
  }
  std::stable_sort(diameters.begin(), diameters.end(), std::greater<double>());
  std::vector<SphereInclusion> out;
  if (diameters.empty()) return out;
  const double r_max = 0.5 * diameters.front();
  const double z_lo = layer.z_bottom + (layer.bottom ? layer.bottom->min() : 0.0);
  const double z_hi = layer.z_top + (layer.top ? layer.top->max() : 0.0);
  Occupancy occ(tile_um, periodic, z_lo, z_hi, 2.0 * r_max);
  out.reserve(diameters.size());
  for (size_t k = 0; k < diameters.size(); ++k) {
    const double r = 0.5 * diameters[k], g = kInclusionGapUm;
    bool placed = false;
    for (int attempt = 0; attempt < kMaxAttempts && !placed; ++attempt) {
      Vec3 c;
      const double xy_lo = periodic ? 0.0 : r + g,
                   xy_span = periodic ? tile_um : tile_um - 2 * (r + g);
      c.x = xy_lo + xy_span * rng.Uniform();
      c.y = xy_lo + xy_span * rng.Uniform();
      c.z = (z_lo + r + g) + (z_hi - z_lo - 2 * (r + g)) * rng.Uniform();
      if (xy_span <= 0 || z_hi - z_lo <= 2 * (r + g)) break;
      if (!InsideLayer(layer, c.z - r - g, c.z + r + g, c.x - r, c.x + r, c.y - r, c.y + r)) {
        continue;
      }
      const bool hit = occ.Overlaps(c, r, [](int, int, const Vec3&) { return true; });
      if (hit) continue;
      occ.Add(c, r, kSphere, static_cast<int>(out.size()));
      out.push_back({c, r});
      placed = true;
    }
    if (!placed) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": could place only ", out.size(), " of ", diameters.size(),
          " spheres without overlap inside the layer (lower the amount or the diameter)"));
    }
  }
  return out;
}

absl::StatusOr<std::vector<PlateletInclusion>> PlacePlatelets(
    const proto::Platelets& spec, const LayerBounds& layer, double tile_um, bool periodic,
    const std::vector<SphereInclusion>& spheres, const std::string& field) {
  Rng rng(MixSeed(spec.seed() == 0 ? 0x5eed5eedULL : spec.seed(), 0x13198a2e03707344ULL));
  const double hw = 0.5 * spec.width_um();
  const double coat = spec.coating_optical_thickness_nm() / proto::CoatingIndex(spec) / 1000.0;
  const double mica_lo = spec.mica_min_thickness_nm() / 1000.0;
  const double mica_hi = spec.mica_max_thickness_nm() / 1000.0;
  const double sigma = Radians(spec.tilt_sigma_deg());
  size_t count = spec.count();
  if (spec.amount_case() == proto::Platelets::kVolumeFraction) {
    const double v_one = spec.width_um() * spec.width_um() * (2 * coat + 0.5 * (mica_lo + mica_hi));
    count = static_cast<size_t>(std::llround(spec.volume_fraction() * tile_um * tile_um *
                                             (layer.z_top - layer.z_bottom) / v_one));
  }
  std::vector<PlateletInclusion> out;
  if (count == 0) return out;
  const double z_lo = layer.z_bottom + (layer.bottom ? layer.bottom->min() : 0.0);
  const double z_hi = layer.z_top + (layer.top ? layer.top->max() : 0.0);
  const double t_max = 2 * coat + mica_hi;
  const double r_bound = std::sqrt(2 * hw * hw + 0.25 * t_max * t_max);
  double r_sphere = 0.0;
  for (const SphereInclusion& s : spheres) r_sphere = std::max(r_sphere, s.radius);
  Occupancy occ(tile_um, periodic, z_lo, z_hi, 2.0 * std::max(r_bound, r_sphere));
  for (size_t i = 0; i < spheres.size(); ++i) {
    occ.Add(spheres[i].center, spheres[i].radius, kSphere, static_cast<int>(i));
  }
  std::vector<Box> boxes;
  out.reserve(count);
  const double g = kInclusionGapUm;
  for (size_t k = 0; k < count; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < kMaxAttempts && !placed; ++attempt) {
      PlateletInclusion p;
      p.half_width = hw;
      const double mica = mica_lo + (mica_hi - mica_lo) * rng.Uniform();
      const double t = 2 * coat + mica;
      p.z[0] = -0.5 * t;
      p.z[1] = p.z[0] + coat;
      p.z[2] = p.z[1] + mica;
      p.z[3] = 0.5 * t;
      const double ax = sigma * rng.Gaussian(), ay = sigma * rng.Gaussian();
      p.n = Normalize(Vec3(std::tan(ax), std::tan(ay), 1.0));
      const Vec3 helper = std::abs(p.n.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
      const Vec3 t0 = Normalize(Cross(p.n, helper)), t1 = Cross(p.n, t0);
      const double psi = 2.0 * kPi * rng.Uniform();
      p.u = t0 * std::cos(psi) + t1 * std::sin(psi);
      p.v = Cross(p.n, p.u);
      p.center = {tile_um * rng.Uniform(), tile_um * rng.Uniform(),
                  z_lo + (z_hi - z_lo) * rng.Uniform()};
      const Box box = BoxOf(p, 0.0);
      const Vec3 e = BoxExtent(box);
      if (!periodic && (box.c.x - e.x < g || box.c.x + e.x > tile_um - g || box.c.y - e.y < g ||
                        box.c.y + e.y > tile_um - g)) {
        continue;
      }
      const double x0 = box.c.x - e.x, x1 = box.c.x + e.x, y0 = box.c.y - e.y, y1 = box.c.y + e.y;
      if (!InsideLayer(layer, box.c.z - e.z - g, box.c.z + e.z + g, x0, x1, y0, y1)) continue;
      const Box grown = BoxOf(p, 0.5 * g);
      if (periodic) {  // nor its own periodic images (a wide platelet on a small tile)
        bool self = false;
        for (const Vec3 shift : {Vec3(tile_um, 0, 0), Vec3(0, tile_um, 0),
                                 Vec3(tile_um, tile_um, 0), Vec3(tile_um, -tile_um, 0)}) {
          self |= BoxesOverlap(grown, grown, shift);
        }
        if (self) continue;
      }
      const bool hit = occ.Overlaps(box.c, r_bound, [&](int kind, int index, const Vec3& d) {
        if (kind == kSphere) {  // d: from this box's centre to the sphere's
          return DistanceToBox(box, d) < spheres[index].radius + g;
        }
        return BoxesOverlap(grown, boxes[index], d);
      });
      if (hit) continue;
      occ.Add(box.c, r_bound, kPlatelet, static_cast<int>(out.size()));
      boxes.push_back(grown);
      out.push_back(p);
      placed = true;
    }
    if (!placed) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ": could place only ", out.size(), " of ", count,
                       " platelets without overlap inside the layer (lower the amount)"));
    }
  }
  return out;
}

std::vector<Vec3> PeriodicOffsets(const Vec3& lo, const Vec3& hi, double w) {
  std::vector<double> xs = {0.0}, ys = {0.0};
  if (lo.x < 0.0) xs.push_back(w);
  if (hi.x > w) xs.push_back(-w);
  if (lo.y < 0.0) ys.push_back(w);
  if (hi.y > w) ys.push_back(-w);
  std::vector<Vec3> out;
  for (double y : ys) {
    for (double x : xs) out.push_back({x, y, 0.0});
  }
  return out;
}

bool SphereRoots(const Vec3& o, const Vec3& d, const Vec3& c, double r, double* t1, double* t2) {
  const Vec3 oc = o - c;
  const double b = Dot(oc, d);
  const double cc = Dot(oc, oc) - r * r;
  const double disc = b * b - cc;
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  const double q = b > 0.0 ? -(b + sq) : (-b + sq);  // the root of larger magnitude
  if (q == 0.0) {
    *t1 = *t2 = 0.0;
    return true;
  }
  const double other = cc / q;
  *t1 = std::min(q, other);
  *t2 = std::max(q, other);
  return true;
}

bool RayTriangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c,
                 double tolerance, double* t, double* b1, double* b2) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = Cross(d, e2);
  const double det = Dot(e1, p);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Vec3 s = o - a;
  const double u = Dot(s, p) * inv;
  if (u < -tolerance || u > 1.0 + tolerance) return false;
  const Vec3 q = Cross(s, e1);
  const double v = Dot(d, q) * inv;
  if (v < -tolerance || u + v > 1.0 + tolerance) return false;
  *t = Dot(e2, q) * inv;
  *b1 = u;
  *b2 = v;
  return true;
}

bool PlateletEntry(const PlateletInclusion& p, const Vec3& o, const Vec3& d, double* t, int* axis,
                   int* side) {
  const Vec3 lo = ToLocal(p, o - p.center), ld = ToLocal(p, d);
  const double lo_b[3] = {-p.half_width, -p.half_width, p.z[0]};
  const double hi_b[3] = {p.half_width, p.half_width, p.z[3]};
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int near_axis = -1, near_side = 0;
  for (int k = 0; k < 3; ++k) {
    const double ok = Comp(lo, k), dk = Comp(ld, k);
    if (std::abs(dk) < 1e-300) {
      if (ok < lo_b[k] || ok > hi_b[k]) return false;
      continue;
    }
    const double ta = (lo_b[k] - ok) / dk, tb = (hi_b[k] - ok) / dk;
    const double tn = std::min(ta, tb), tf = std::max(ta, tb);
    if (tn > t_near) {
      t_near = tn;
      near_axis = k;
      near_side = dk > 0.0 ? -1 : 1;
    }
    t_far = std::min(t_far, tf);
  }
  // From outside only: a ray on (or in) the box has t_near <= 0.
  if (near_axis < 0 || t_near > t_far || t_near <= 1e-12) return false;
  *t = t_near;
  *axis = near_axis;
  *side = near_side;
  return true;
}

}  // namespace gonio::worker
