// The geodesic capture sphere of the paper's section 3.1: the 8 faces of an octahedron are the
// roots of 8 quadtrees; a child triangle's vertices are the normalised edge midpoints of its
// parent. Cells are spherical triangles bounded by great-circle arcs, so the four children of a
// cell tile it exactly.
#ifndef GONIO_STORAGE_SPHERE_H_
#define GONIO_STORAGE_SPHERE_H_

#include <array>
#include <cstdint>

#include "gonio/storage/vec3.h"

namespace gonio::storage {

// A cell key packs root and child path in 64 bits:
//   bits 63..61 root face (0..7), bits 60..56 level (0..kMaxLevel), bits 2l-1..2l-2 of the low 56
//   bits the child index (0..3) taken at level l (level 1 in the lowest two bits).
using CellKey = uint64_t;
inline constexpr int kMaxLevel = 28;

// Root r is the octant with x < 0 iff bit 0, y < 0 iff bit 1, z < 0 iff bit 2 (a -0.0 or +0.0
// coordinate counts as non-negative). Roots 0..3 are the upper hemisphere.
CellKey RootKey(int root);
int KeyRoot(CellKey key);
int KeyLevel(CellKey key);
CellKey ChildKey(CellKey key, int child);  // child in 0..3; key's level < kMaxLevel
CellKey ParentKey(CellKey key);            // key's level > 0
int KeyChildIndex(CellKey key);            // the last child index of the path; level > 0

// Vertices of a cell, counter-clockwise seen from outside the sphere. Children of (a, b, c) with
// ab, bc, ca the normalised midpoints: 0 = (a, ab, ca), 1 = (ab, b, bc), 2 = (ca, bc, c),
// 3 = (bc, ca, ab).
struct Triangle {
  Vec3 a, b, c;
};
Triangle CellTriangle(CellKey key);
std::array<Triangle, 4> Subdivide(const Triangle& t);

// Exact solid angle of a spherical triangle with unit vertices (Van Oosterom and Strackee 1983).
double SolidAngle(const Triangle& t);
double CellSolidAngle(CellKey key);

// Projected solid angle, the integral of |cos theta| = |z| over the triangle: the exact form of
// the dw_k cos(theta_k) of eq. 9 (a Lambertian BRDF evaluates to rho/pi in a cell of any size).
// Lambert's polygon formula, |1/2 sum_i Theta_i (z . Gamma_i)|; exact for triangles that do not
// cross z = 0, which holds for every cell (each root is one octant). Its relative rounding
// error grows like 1e-16 / (angular size): about 1e-10 for a level-20 cell.
double ProjectedSolidAngle(const Triangle& t);
double CellProjectedSolidAngle(CellKey key);

// Which child of `t` holds direction d (unit, inside t). Every direction falls in exactly one
// child: children 0, 1, 2 are tested in order with strict inequalities, 3 takes the rest.
int ChildContaining(const Triangle& t, const Vec3& d);

// The cell at `level` (clamped to 0..kMaxLevel) that holds direction d (any non-zero vector,
// not necessarily unit). Total: every direction, octahedron vertices and edges included, lands
// in exactly one cell of every level, and the cell at level l + 1 is a child of the one at l.
CellKey LocateCell(const Vec3& d, int level);
int RootOf(const Vec3& d);

// Whether cell `key` contains the direction (consistent with LocateCell).
bool CellContains(CellKey key, const Vec3& d);

// Normalised centroid of a cell's vertices.
Vec3 CellCenter(CellKey key);

// A convex spherical polygon with great-circle edges, counter-clockwise seen from outside: what
// is left of a (rotated) cell after clipping it to one hemisphere. n == 0: empty.
struct SphericalPolygon {
  std::array<Vec3, 4> v;
  int n = 0;
};

// The part of triangle t with z >= 0 (upper) or z <= 0 (lower): Sutherland-Hodgman against the
// great circle z = 0, the new vertices normalised points of the cut edges. A triangle clipped by
// one half-space keeps at most four vertices.
SphericalPolygon ClipToHemisphere(const Triangle& t, bool upper);

// Solid angle and projected solid angle (the integral of |z|) of a convex polygon lying in one
// hemisphere: fan triangles from v[0] with SolidAngle and ProjectedSolidAngle.
double PolygonSolidAngle(const SphericalPolygon& p);
double PolygonProjectedSolidAngle(const SphericalPolygon& p);

// A direction uniformly distributed in solid angle over spherical triangle t, from two uniform
// numbers in [0, 1): Arvo's inversion ("Stratified sampling of spherical triangles", SIGGRAPH
// 1995) in the arrangement of pbrt-v4. Below 1e-9 sr, where the angle sums lose their digits,
// the flat triangle is sampled and projected (non-uniform by about the solid angle itself).
Vec3 SampleSphericalTriangle(const Triangle& t, double u1, double u2);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_SPHERE_H_
