// The geodesic capture sphere (paper 3.1): keys, exact solid angles, and that every direction
// falls in exactly one cell of every level.
#include "gonio/storage/sphere.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

namespace gonio::storage {
namespace {

// Neumaier's compensated sum: the cells' solid angles are summed to a 1e-12 check.
struct CompensatedSum {
  double sum = 0, c = 0;
  void Add(double x) {
    const double t = sum + x;
    c += std::abs(sum) >= std::abs(x) ? (sum - t) + x : (x - t) + sum;
    sum = t;
  }
  double value() const { return sum + c; }
};

void ForEachCell(int level, const std::function<void(CellKey, const Triangle&)>& f) {
  std::function<void(CellKey, const Triangle&)> rec = [&](CellKey k, const Triangle& t) {
    if (KeyLevel(k) == level) return f(k, t);
    const auto children = Subdivide(t);
    for (int c = 0; c < 4; ++c) rec(ChildKey(k, c), children[c]);
  };
  for (int r = 0; r < 8; ++r) rec(RootKey(r), CellTriangle(RootKey(r)));
}

std::vector<CellKey> CellsAtLevel(int level) {
  std::vector<CellKey> keys;
  ForEachCell(level, [&](CellKey k, const Triangle&) { keys.push_back(k); });
  return keys;
}

// Signed margin of d inside t: the smallest sine of its angle to the three edge planes. The
// edge normals are p x (q - p), which keeps their precision for the short edges of deep cells.
double Margin(const Triangle& t, const Vec3& d) {
  const Vec3 u = Normalize(d);
  const Vec3* v[3] = {&t.a, &t.b, &t.c};
  double m = 1e300;
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = *v[i];
    m = std::min(m, Dot(u, Normalize(Cross(p, *v[(i + 1) % 3] - p))));
  }
  return m;
}

TEST(CellKeys, PackingRoundTrips) {
  EXPECT_EQ(RootKey(5), uint64_t{5} << 61);
  EXPECT_EQ(ChildKey(RootKey(5), 2), (uint64_t{5} << 61) | (uint64_t{1} << 56) | 2);
  EXPECT_EQ(ChildKey(ChildKey(RootKey(0), 1), 3), (uint64_t{2} << 56) | (3 << 2) | 1);
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 2000; ++trial) {
    const int root = int(rng() % 8);
    const int level = int(rng() % (kMaxLevel + 1));
    std::vector<int> path;
    CellKey k = RootKey(root);
    for (int l = 0; l < level; ++l) {
      path.push_back(int(rng() % 4));
      k = ChildKey(k, path.back());
    }
    ASSERT_EQ(KeyRoot(k), root);
    ASSERT_EQ(KeyLevel(k), level);
    for (int l = level; l > 0; --l) {
      ASSERT_EQ(KeyChildIndex(k), path[l - 1]);
      const CellKey parent = ParentKey(k);
      ASSERT_EQ(ChildKey(parent, path[l - 1]), k);
      ASSERT_EQ(KeyRoot(parent), root);
      k = parent;
    }
    ASSERT_EQ(k, RootKey(root));
  }
}

TEST(Cells, RootsAreOctantsCounterClockwise) {
  for (int r = 0; r < 8; ++r) {
    const Triangle t = CellTriangle(RootKey(r));
    EXPECT_GT(Dot(t.a, Cross(t.b, t.c)), 0) << "root " << r;
    const Vec3 centre = CellCenter(RootKey(r));
    EXPECT_EQ(RootOf(centre), r);
    EXPECT_EQ((centre.x < 0) + 2 * (centre.y < 0) + 4 * (centre.z < 0), r);
    EXPECT_NEAR(SolidAngle(t), kPi / 2, 1e-15);
  }
  EXPECT_EQ(RootOf({-0.0, -0.0, -0.0}), 0);
  EXPECT_EQ(RootOf({-1, 0.0, -0.0}), 1);
  EXPECT_EQ(RootOf({-0.0, -1, -1}), 6);
}

TEST(Cells, ChildrenAreTheSubdivisionAndCounterClockwise) {
  for (int level = 0; level <= 4; ++level) {
    ForEachCell(level, [&](CellKey k, const Triangle& t) {
      const Triangle u = CellTriangle(k);
      ASSERT_TRUE(u.a == t.a && u.b == t.b && u.c == t.c) << k;
      ASSERT_GT(Dot(t.a, Cross(t.b, t.c)), 0) << k;
      // The parent's vertices lie in the corner children.
      ASSERT_EQ(ChildContaining(t, t.a), 0);
      ASSERT_EQ(ChildContaining(t, t.b), 1);
      ASSERT_EQ(ChildContaining(t, t.c), 2);
      ASSERT_EQ(ChildContaining(t, Normalize(t.a + t.b + t.c)), 3);
    });
  }
}

TEST(Cells, SolidAnglesOfEveryLevelSumTo4Pi) {
  for (int level = 0; level <= 8; ++level) {
    CompensatedSum sum, up, down;
    size_t n = 0;
    ForEachCell(level, [&](CellKey k, const Triangle& t) {
      sum.Add(SolidAngle(t));
      (KeyRoot(k) < 4 ? up : down).Add(ProjectedSolidAngle(t));
      ++n;
    });
    EXPECT_EQ(n, size_t(8) << (2 * level));
    EXPECT_NEAR(sum.value(), 4 * kPi, 1e-12) << "level " << level;
    // The projected solid angle of a hemisphere is pi.
    EXPECT_NEAR(up.value(), kPi, 1e-12) << "level " << level;
    EXPECT_NEAR(down.value(), kPi, 1e-12) << "level " << level;
    std::printf("level %d: %zu cells, sum of solid angles - 4 pi = %.3g\n", level, n,
                sum.value() - 4 * kPi);
  }
}

TEST(Cells, SolidAngleBeyondHalfPiAndProjectedClosedForms) {
  // A triangle with three vertices on the equator spans a hemisphere (2 pi): atan2, not atan.
  const Triangle equator{{1, 0, 0}, {-0.5, std::sqrt(0.75), 0}, {-0.5, -std::sqrt(0.75), 0}};
  EXPECT_NEAR(SolidAngle(equator), 2 * kPi, 1e-14);
  // A spherical triangle with the pole and two equator points dphi apart: Omega = dphi,
  // projected solid angle dphi / 2.
  for (double dphi : {0.1, 1.0, 2.5}) {
    const Triangle t{{0, 0, 1}, {1, 0, 0}, {std::cos(dphi), std::sin(dphi), 0}};
    EXPECT_NEAR(SolidAngle(t), dphi, 1e-14);
    EXPECT_NEAR(ProjectedSolidAngle(t), dphi / 2, 1e-14);
  }
  EXPECT_NEAR(CellProjectedSolidAngle(RootKey(0)), kPi / 4, 1e-15);
  EXPECT_NEAR(CellProjectedSolidAngle(RootKey(7)), kPi / 4, 1e-15);
  // Deep cells: the exact value agrees with dw cos(theta_centre) to second order in the size.
  const Vec3 d = Normalize({0.3, -0.2, 0.7});
  // Lambert's formula sums terms of the cell's size to a result of its size squared, so its
  // relative rounding error grows like 1e-16 / size: 1e-10 at level 20, the deepest a plan allows.
  for (int level : {6, 12, 20}) {
    const CellKey k = LocateCell(d, level);
    const double approx = CellSolidAngle(k) * CellCenter(k).z;
    const double h = std::sqrt(CellSolidAngle(k));
    EXPECT_NEAR(CellProjectedSolidAngle(k) / approx, 1.0, h * h + 1e-15 / h) << "level " << level;
  }
}

// The directions that stress the boundaries: octahedron vertices with every sign of zero,
// points on the 12 edges and on the coordinate planes, and the vertices of level-5 cells
// (which are edge points of every deeper level).
std::vector<Vec3> BoundaryDirections() {
  std::vector<Vec3> dirs;
  const double zeros[2] = {0.0, -0.0};
  for (int axis = 0; axis < 3; ++axis) {
    for (double s : {1.0, -1.0}) {
      for (double z1 : zeros) {
        for (double z2 : zeros) {
          double v[3];
          v[axis] = s;
          v[(axis + 1) % 3] = z1;
          v[(axis + 2) % 3] = z2;
          dirs.push_back({v[0], v[1], v[2]});
        }
      }
    }
  }
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, kPi / 2);
  for (int axis = 0; axis < 3; ++axis) {  // the edge between the other two axes
    for (double s1 : {1.0, -1.0}) {
      for (double s2 : {1.0, -1.0}) {
        for (double z : zeros) {
          std::vector<double> angles = {kPi / 4, 1e-300, 1e-9, kPi / 2 - 1e-9, kPi / 6};
          for (int i = 0; i < 40; ++i) angles.push_back(u(rng));
          for (double t : angles) {
            double v[3];
            v[axis] = z;
            v[(axis + 1) % 3] = s1 * std::cos(t);
            v[(axis + 2) % 3] = s2 * std::sin(t);
            dirs.push_back({v[0], v[1], v[2]});
          }
        }
      }
    }
  }
  ForEachCell(5, [&](CellKey, const Triangle& t) {
    dirs.push_back(t.a);
    dirs.push_back(Normalize(t.a + t.b));
    dirs.push_back(-t.a);
  });
  return dirs;
}

std::vector<Vec3> RandomDirections(int n) {
  std::mt19937_64 rng(1994);
  std::normal_distribution<double> g;
  std::vector<Vec3> dirs;
  while (int(dirs.size()) < n) {
    const Vec3 v(g(rng), g(rng), g(rng));
    if (Length(v) > 1e-6) dirs.push_back(Normalize(v));
  }
  return dirs;
}

// LocateCell is total and consistent: the cell at every level is the parent of the one below,
// reached by ChildContaining, CellContains agrees, and the cell's triangle really holds d.
void CheckLocate(const Vec3& d, double tol) {
  constexpr int kDeepest = 8;
  const CellKey deepest = LocateCell(d, kDeepest);
  CellKey k = deepest;
  for (int level = kDeepest; level >= 0; --level) {
    ASSERT_EQ(LocateCell(d, level), k) << "level " << level;
    ASSERT_EQ(KeyLevel(k), level);
    ASSERT_TRUE(CellContains(k, d)) << "level " << level;
    const Triangle t = CellTriangle(k);
    ASSERT_GE(Margin(t, d), -tol) << "level " << level << " d=(" << d.x << "," << d.y << "," << d.z
                                  << ")";
    if (level < kDeepest) {
      const CellKey below = LocateCell(d, level + 1);
      ASSERT_EQ(ChildContaining(t, d), KeyChildIndex(below));
      for (int c = 0; c < 4; ++c) {
        ASSERT_EQ(CellContains(ChildKey(k, c), d), c == KeyChildIndex(below));
      }
    }
    if (level > 0) k = ParentKey(k);
  }
}

TEST(Cells, BoundaryDirectionsFallInExactlyOneCellOfEveryLevel) {
  const std::vector<Vec3> dirs = BoundaryDirections();
  std::vector<std::vector<CellKey>> cells;
  for (int level = 0; level <= 3; ++level) cells.push_back(CellsAtLevel(level));
  for (const Vec3& d : dirs) {
    CheckLocate(d, 1e-15);
    if (HasFatalFailure()) return;
    for (int level = 0; level <= 3; ++level) {
      int holders = 0;
      for (CellKey k : cells[level]) holders += CellContains(k, d);
      ASSERT_EQ(holders, 1) << "level " << level;
    }
  }
  std::printf("%zu boundary directions checked\n", dirs.size());
}

TEST(Cells, RandomDirectionsFallInExactlyOneCellOfEveryLevel) {
  const std::vector<Vec3> dirs = RandomDirections(100000);
  std::vector<CellKey> level3 = CellsAtLevel(3);
  std::vector<std::array<Vec3, 3>> planes3;  // unit normals of each level-3 cell's edges
  for (CellKey k : level3) {
    const Triangle t = CellTriangle(k);
    planes3.push_back(
        {Normalize(Cross(t.a, t.b)), Normalize(Cross(t.b, t.c)), Normalize(Cross(t.c, t.a))});
  }
  int interior = 0;
  for (const Vec3& d : dirs) {
    CheckLocate(d, 1e-15);
    if (HasFatalFailure()) return;
    // Geometrically, by brute force: a direction clear of every edge lies in one triangle.
    int holders = 0, owner = -1;
    double closest = 1e300;
    for (size_t i = 0; i < planes3.size(); ++i) {
      const auto& n = planes3[i];
      const double m = std::min({Dot(d, n[0]), Dot(d, n[1]), Dot(d, n[2])});
      if (m >= 0) ++holders, owner = int(i);
      closest = std::min(closest, std::abs(m));
    }
    if (closest > 1e-12) {
      ++interior;
      ASSERT_EQ(holders, 1);
      ASSERT_EQ(level3[owner], LocateCell(d, 3));
    }
    int contains = 0;
    for (CellKey k : level3) contains += CellContains(k, d);
    ASSERT_EQ(contains, 1);
  }
  EXPECT_GT(interior, 99000);
}

}  // namespace
}  // namespace gonio::storage
