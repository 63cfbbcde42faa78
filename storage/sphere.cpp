#include "gonio/storage/sphere.h"

#include <algorithm>
#include <cmath>

#include "sphere_split.h"

namespace gonio::storage {
namespace {

constexpr int kRootShift = 61;
constexpr int kLevelShift = 56;
constexpr uint64_t kPathMask = (uint64_t{1} << kLevelShift) - 1;

uint64_t KeyPath(CellKey key) { return key & kPathMask; }
CellKey MakeKey(int root, int level, uint64_t path) {
  return (uint64_t(root) << kRootShift) | (uint64_t(level) << kLevelShift) | path;
}

// The octant of root r, counter-clockwise from outside: (X, Y, Z) when the octant keeps the
// orientation of the first one (an even number of negative axes), else (X, Z, Y).
Triangle RootTriangle(int root) {
  const double sx = (root & 1) ? -1.0 : 1.0;
  const double sy = (root & 2) ? -1.0 : 1.0;
  const double sz = (root & 4) ? -1.0 : 1.0;
  const Vec3 x(sx, 0, 0), y(0, sy, 0), z(0, 0, sz);
  if (sx * sy * sz > 0) return {x, y, z};
  return {x, z, y};
}

// p x q for unit vectors that may be close: written as p x (q - p), whose difference is nearly
// exact, so the result keeps its relative precision when |p x q| is small.
Vec3 StableCross(const Vec3& p, const Vec3& q) { return Cross(p, q - p); }

}  // namespace

CellKey RootKey(int root) { return MakeKey(root & 7, 0, 0); }
int KeyRoot(CellKey key) { return int(key >> kRootShift); }
int KeyLevel(CellKey key) { return int((key >> kLevelShift) & 31); }

CellKey ChildKey(CellKey key, int child) {
  const int level = KeyLevel(key);
  return MakeKey(KeyRoot(key), level + 1, KeyPath(key) | (uint64_t(child & 3) << (2 * level)));
}

CellKey ParentKey(CellKey key) {
  const int level = KeyLevel(key);
  return MakeKey(KeyRoot(key), level - 1, KeyPath(key) & ~(uint64_t{3} << (2 * (level - 1))));
}

int KeyChildIndex(CellKey key) { return int((KeyPath(key) >> (2 * (KeyLevel(key) - 1))) & 3); }

std::array<Triangle, 4> Subdivide(const Triangle& t) {
  const Vec3 ab = Normalize(t.a + t.b);
  const Vec3 bc = Normalize(t.b + t.c);
  const Vec3 ca = Normalize(t.c + t.a);
  return {Triangle{t.a, ab, ca}, Triangle{ab, t.b, bc}, Triangle{ca, bc, t.c},
          Triangle{bc, ca, ab}};
}

Triangle CellTriangle(CellKey key) {
  Triangle t = RootTriangle(KeyRoot(key));
  const int level = KeyLevel(key);
  const uint64_t path = KeyPath(key);
  for (int l = 0; l < level; ++l) t = Subdivide(t)[(path >> (2 * l)) & 3];
  return t;
}

// Van Oosterom and Strackee (1983), IEEE Trans. Biomed. Eng. 30(2):125, in the form that
// tolerates vertices a rounding error away from unit length:
//   tan(W/2) = |a.(b x c)| / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|).
// atan2 keeps it right past W = pi. a.(b x c) = a.((b - a) x (c - a)) avoids the cancellation
// that would otherwise cost small cells their precision.
double SolidAngle(const Triangle& t) {
  const Vec3 &a = t.a, &b = t.b, &c = t.c;
  const double num = std::abs(Dot(a, Cross(b - a, c - a)));
  const double la = Length(a), lb = Length(b), lc = Length(c);
  const double den = la * lb * lc + Dot(a, b) * lc + Dot(a, c) * lb + Dot(b, c) * la;
  return 2.0 * std::atan2(num, den);
}

double CellSolidAngle(CellKey key) { return SolidAngle(CellTriangle(key)); }

// Lambert's formula for the vector irradiance of a spherical polygon (Arvo 1995): the integral
// of the direction over the triangle is 1/2 sum_i Theta_i Gamma_i, Theta_i the arc of edge i and
// Gamma_i the unit normal of its great circle, pointing inside for counter-clockwise vertices.
double ProjectedSolidAngle(const Triangle& t) {
  const Vec3* v[3] = {&t.a, &t.b, &t.c};
  double sum = 0;
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = *v[i];
    const Vec3& q = *v[(i + 1) % 3];
    const Vec3 n = StableCross(p, q);
    const double s = Length(n);
    if (s == 0) continue;
    sum += std::atan2(s, Dot(p, q)) * (n.z / s);
  }
  return 0.5 * std::abs(sum);
}

double CellProjectedSolidAngle(CellKey key) { return ProjectedSolidAngle(CellTriangle(key)); }

int ChildContaining(const Triangle& t, const Vec3& d) {
  return internal::ChildSplitter(Subdivide(t))(d);
}

int RootOf(const Vec3& d) {
  // Comparisons, not signbit: -0.0 counts as non-negative, like +0.0.
  return (d.x < 0 ? 1 : 0) | (d.y < 0 ? 2 : 0) | (d.z < 0 ? 4 : 0);
}

CellKey LocateCell(const Vec3& d, int level) {
  level = std::clamp(level, 0, kMaxLevel);
  const int root = RootOf(d);
  Triangle t = RootTriangle(root);
  uint64_t path = 0;
  for (int l = 0; l < level; ++l) {
    const std::array<Triangle, 4> children = Subdivide(t);
    const int c = internal::ChildSplitter(children)(d);
    path |= uint64_t(c) << (2 * l);
    t = children[c];
  }
  return MakeKey(root, level, path);
}

bool CellContains(CellKey key, const Vec3& d) {
  if (RootOf(d) != KeyRoot(key)) return false;
  Triangle t = RootTriangle(KeyRoot(key));
  const int level = KeyLevel(key);
  const uint64_t path = KeyPath(key);
  for (int l = 0; l < level; ++l) {
    const std::array<Triangle, 4> children = Subdivide(t);
    const int want = int((path >> (2 * l)) & 3);
    if (internal::ChildSplitter(children)(d) != want) return false;
    t = children[want];
  }
  return true;
}

Vec3 CellCenter(CellKey key) {
  const Triangle t = CellTriangle(key);
  return Normalize(t.a + t.b + t.c);
}

SphericalPolygon ClipToHemisphere(const Triangle& t, bool upper) {
  const Vec3 v[3] = {t.a, t.b, t.c};
  const double sign = upper ? 1.0 : -1.0;
  SphericalPolygon out;
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = v[i];
    const Vec3& q = v[(i + 1) % 3];
    const double pz = sign * p.z, qz = sign * q.z;
    if (pz >= 0 && out.n < 4) out.v[out.n++] = p;
    // Only a strict sign change cuts the edge: a vertex on z = 0 is kept as it is.
    if ((pz > 0 && qz < 0) || (pz < 0 && qz > 0)) {
      // |q.z| p + |p.z| q: the positive combination, so on the arc between p and q.
      Vec3 r = p * std::abs(q.z) + q * std::abs(p.z);
      r.z = 0.0;
      if (out.n < 4) out.v[out.n++] = Normalize(r);
    }
  }
  if (out.n < 3) out.n = 0;
  return out;
}

double PolygonSolidAngle(const SphericalPolygon& p) {
  double sum = 0;
  for (int i = 1; i + 1 < p.n; ++i) sum += SolidAngle({p.v[0], p.v[i], p.v[i + 1]});
  return sum;
}

double PolygonProjectedSolidAngle(const SphericalPolygon& p) {
  double sum = 0;
  for (int i = 1; i + 1 < p.n; ++i) sum += ProjectedSolidAngle({p.v[0], p.v[i], p.v[i + 1]});
  return sum;
}

namespace {

// The angle between unit vectors without acos's loss of digits near 0 and pi (pbrt-v4).
double AngleBetween(const Vec3& a, const Vec3& b) {
  if (Dot(a, b) < 0) return kPi - 2 * std::asin(std::min(1.0, Length(a + b) / 2));
  return 2 * std::asin(std::min(1.0, Length(b - a) / 2));
}

// The part of v orthogonal to unit w, normalised.
Vec3 GramSchmidt(const Vec3& v, const Vec3& w) { return Normalize(v - w * Dot(v, w)); }

}  // namespace

// Arvo (1995): choose the sub-triangle (a, b, c') of area u1 * area by placing c' on arc ac, then
// a point on arc b c' at the height that splits it in proportion u2.
Vec3 SampleSphericalTriangle(const Triangle& t, double u1, double u2) {
  const Vec3 &a = t.a, &b = t.b, &c = t.c;
  if (!(SolidAngle(t) > 1e-9)) {
    const double su = std::sqrt(u1);
    const double wa = 1 - su, wb = u2 * su;
    return Normalize(a * wa + b * wb + c * (1 - wa - wb));
  }
  const Vec3 n_ab = Normalize(StableCross(a, b));
  const Vec3 n_bc = Normalize(StableCross(b, c));
  const Vec3 n_ca = Normalize(StableCross(c, a));
  const double alpha = AngleBetween(n_ab, -n_ca);
  const double beta = AngleBetween(n_bc, -n_ab);
  const double gamma = AngleBetween(n_ca, -n_bc);
  const double area_pi = alpha + beta + gamma;      // area + pi
  const double ap_pi = kPi + u1 * (area_pi - kPi);  // sub-triangle's area + pi
  const double cos_alpha = std::cos(alpha), sin_alpha = std::sin(alpha);
  const double sin_phi = std::sin(ap_pi) * cos_alpha - std::cos(ap_pi) * sin_alpha;
  const double cos_phi = std::cos(ap_pi) * cos_alpha + std::sin(ap_pi) * sin_alpha;
  const double k1 = cos_phi + cos_alpha;
  const double k2 = sin_phi - sin_alpha * Dot(a, b);
  double cos_bp = (k2 + (k2 * cos_phi - k1 * sin_phi) * cos_alpha) /
                  ((k2 * sin_phi + k1 * cos_phi) * sin_alpha);
  cos_bp = std::clamp(cos_bp, -1.0, 1.0);
  const double sin_bp = std::sqrt(std::max(0.0, 1 - cos_bp * cos_bp));
  const Vec3 cp = a * cos_bp + GramSchmidt(c, a) * sin_bp;
  const double cos_theta = 1 - u2 * (1 - Dot(cp, b));
  const double sin_theta = std::sqrt(std::max(0.0, 1 - cos_theta * cos_theta));
  return Normalize(b * cos_theta + GramSchmidt(cp, b) * sin_theta);
}

}  // namespace gonio::storage
