// Tr and Tt (paper 3.3), hemisphere clipping of rotated cells, and Arvo's uniform sampling of
// spherical triangles.
#include "gonio/storage/transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gonio/storage/capture_tree.h"
#include "gonio/storage/sphere.h"

namespace gonio::storage {
namespace {

double Det(const Rotation& r) { return Dot(r.r0, Cross(r.r1, r.r2)); }

void ExpectRotation(const Rotation& r) {
  EXPECT_NEAR(Det(r), 1.0, 1e-14);
  EXPECT_NEAR(Dot(r.r0, r.r1), 0.0, 1e-15);
  EXPECT_NEAR(Dot(r.r1, r.r2), 0.0, 1e-15);
  EXPECT_NEAR(Length(r.r0), 1.0, 1e-15);
  EXPECT_NEAR(Length(r.r2), 1.0, 1e-15);
}

TEST(Transform, TrTakesTheMirrorDirectionToThePole) {
  for (double theta : {0.0, 10.0, 35.0, 80.0, 89.9}) {
    for (double phi : {0.0, 30.0, 90.0, 200.0, -45.0}) {
      const Rotation tr = ReflectionTransform(theta, phi);
      ExpectRotation(tr);
      const Vec3 v = tr.Apply(DirectionFromAngles(theta, phi + 180));
      EXPECT_NEAR(v.z, 1.0, 1e-15) << theta << " " << phi;
      EXPECT_NEAR(std::hypot(v.x, v.y), 0.0, 1e-15);
      // The paper's construction: -(phi + 180) about the normal, then -theta about y.
      const Vec3 d = DirectionFromAngles(50, 10);
      const double b = Radians(-(phi + 180)), t = Radians(-theta);
      const Vec3 z{d.x * std::cos(b) - d.y * std::sin(b), d.x * std::sin(b) + d.y * std::cos(b),
                   d.z};
      const Vec3 y{z.x * std::cos(t) + z.z * std::sin(t), z.y,
                   -z.x * std::sin(t) + z.z * std::cos(t)};
      const Vec3 got = tr.Apply(d);
      EXPECT_NEAR(got.x, y.x, 1e-14);
      EXPECT_NEAR(got.y, y.y, 1e-14);
      EXPECT_NEAR(got.z, y.z, 1e-14);
      // The incident direction itself goes 2 theta from the pole.
      EXPECT_NEAR(Dot(tr.Apply(DirectionFromAngles(theta, phi)), Vec3(0, 0, 1)),
                  std::cos(Radians(2 * theta)), 1e-14);
    }
  }
}

TEST(Transform, TtTakesTheIdealTransmissionDirectionToThePole) {
  for (const auto& [na, nb] : {std::pair{1.0, 1.0}, {1.0, 1.5}, {1.33, 1.0}, {1.0, 2.4}}) {
    for (double theta : {0.0, 20.0, 45.0, 70.0}) {
      for (double phi : {0.0, 120.0}) {
        const double st = na / nb * std::sin(Radians(theta));
        const Rotation tt = TransmissionTransform(theta, phi, na, nb);
        ExpectRotation(tt);
        if (st >= 1) {
          EXPECT_EQ(IdealTransmissionThetaDeg(theta, na, nb), 90.0);
          continue;
        }
        const double theta_t = Degrees(std::asin(st));
        EXPECT_NEAR(IdealTransmissionThetaDeg(theta, na, nb), theta_t, 1e-12);
        // Snell's transmitted direction: below the surface, across the normal from the incident.
        const Vec3 ideal = DirectionFromAngles(180 - theta_t, phi + 180);
        const Vec3 v = tt.Apply(ideal);
        EXPECT_NEAR(v.z, 1.0, 1e-15) << na << " " << nb << " " << theta << " " << phi;
      }
    }
  }
  // Past the critical angle (1.33 -> 1: 48.75 degrees) the grazing direction stands in, so Tt
  // moves continuously through it.
  const Rotation below = TransmissionTransform(48.7, 0, 1.33, 1.0);
  const Rotation above = TransmissionTransform(48.8, 0, 1.33, 1.0);
  EXPECT_NEAR(Length(below.r2 - above.r2), 0.0, 0.05);
  EXPECT_NEAR(above.r2.z, 0.0, 1e-15);
  // The straight-through frame of an opaque backing: n_backing = n_ambient.
  const Rotation straight = TransmissionTransform(30, 0, 1.2, 1.2);
  EXPECT_NEAR(straight.Apply(-DirectionFromAngles(30, 0)).z, 1.0, 1e-15);
}

TEST(Transform, CaptureFrameComesFromTheMaterial) {
  proto::Material m;
  m.set_ambient_index(1.2);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(1.7);
  proto::Direction in;
  in.set_theta_deg(30);
  in.set_phi_deg(15);
  CaptureFrame f = CaptureFrameFor(m, in);
  EXPECT_EQ(f.n_ambient, 1.2);
  EXPECT_EQ(f.n_backing, 1.7);
  EXPECT_TRUE(f.specular);
  EXPECT_EQ(f.cell_frame(), proto::CELL_FRAME_SPECULAR);
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  f = CaptureFrameFor(m, in);
  EXPECT_EQ(f.n_backing, 1.2);  // opaque: straight through
  const Rotation id = SurfaceFrame().ExitTransform(true);
  EXPECT_EQ(id.Apply(Vec3(0.1, 0.2, 0.3)), Vec3(0.1, 0.2, 0.3));
  // Rounding about the pole is removed: the mirror direction is exactly +z.
  const Vec3 v = ToCaptureFrame(f.ExitTransform(false), DirectionFromAngles(30, 195));
  EXPECT_EQ(v, Vec3(0, 0, 1));
}

// Exact solid angles and projected solid angles of the parts of a cell on either side of the
// horizon: they add up to the whole, and match a fine quadrature.
TEST(Clip, PartsOfARotatedCellAddUpAndMatchQuadrature) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const CellKey key = LocateCell(DirectionFromAngles(90 * u(rng), 360 * u(rng)), 1 + trial % 4);
    const Rotation r = ReflectionTransform(80 * u(rng), 360 * u(rng));
    const Triangle c = CellTriangle(key);
    const Triangle t{r.ApplyInverse(c.a), r.ApplyInverse(c.b), r.ApplyInverse(c.c)};
    const SphericalPolygon up = ClipToHemisphere(t, true), down = ClipToHemisphere(t, false);
    EXPECT_NEAR(PolygonSolidAngle(up) + PolygonSolidAngle(down), SolidAngle(t), 1e-13);
    // Quadrature of |z| and of the indicator over level-7 sub-triangles of t.
    std::vector<Triangle> tris = {t};
    for (int l = 0; l < 7; ++l) {
      std::vector<Triangle> next;
      for (const Triangle& x : tris) {
        for (const Triangle& ch : Subdivide(x)) next.push_back(ch);
      }
      tris = std::move(next);
    }
    double omega_up = 0, proj_up = 0, proj_down = 0;
    for (const Triangle& x : tris) {
      const Vec3 m = Normalize(x.a + x.b + x.c);
      const double w = SolidAngle(x);
      if (m.z >= 0) {
        omega_up += w;
        proj_up += w * m.z;
      } else {
        proj_down -= w * m.z;
      }
    }
    const double tol = 2e-3 * SolidAngle(t);
    EXPECT_NEAR(PolygonSolidAngle(up), omega_up, tol) << trial;
    EXPECT_NEAR(PolygonProjectedSolidAngle(up), proj_up, tol) << trial;
    EXPECT_NEAR(PolygonProjectedSolidAngle(down), proj_down, tol) << trial;
  }
  // An unrotated cell is left as it is.
  const Triangle c = CellTriangle(LocateCell(DirectionFromAngles(40, 20), 3));
  const SphericalPolygon p = ClipToHemisphere(c, true);
  ASSERT_EQ(p.n, 3);
  EXPECT_EQ(PolygonProjectedSolidAngle(p), ProjectedSolidAngle(c));
  EXPECT_EQ(ClipToHemisphere(c, false).n, 0);
}

// Arvo's sampling is uniform in solid angle: a chi-square test of the sample counts in the 64
// level-3 sub-triangles against their solid angles, for a large, a rotated and a tiny triangle.
TEST(Arvo, SamplesAreUniformInSolidAngle) {
  const Rotation r = ReflectionTransform(33, 71);
  const Triangle octant = CellTriangle(RootKey(0));
  const Triangle small = CellTriangle(LocateCell(DirectionFromAngles(61, 17), 11));
  const Triangle turned{r.Apply(octant.a), r.Apply(octant.b), r.Apply(octant.c)};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (const Triangle& t : {octant, turned, small, CellTriangle(LocateCell({1, 2, 3}, 5))}) {
    std::vector<Triangle> subs = {t};
    for (int l = 0; l < 3; ++l) {
      std::vector<Triangle> next;
      for (const Triangle& x : subs) {
        for (const Triangle& ch : Subdivide(x)) next.push_back(ch);
      }
      subs = std::move(next);
    }
    constexpr int kSamples = 200000;
    std::vector<int> count(subs.size(), 0);
    for (int i = 0; i < kSamples; ++i) {
      const Vec3 d = SampleSphericalTriangle(t, u(rng), u(rng));
      ASSERT_NEAR(Length(d), 1.0, 1e-12);
      // Which sub-triangle: descend with the same splitting test as the cells.
      Triangle x = t;
      int index = 0;
      for (int l = 0; l < 3; ++l) {
        const int c = ChildContaining(x, d);
        index = index * 4 + c;
        x = Subdivide(x)[c];
      }
      ++count[index];
    }
    // subs is in the same depth-first order as index.
    const double omega = SolidAngle(t);
    double x2 = 0;
    for (size_t k = 0; k < subs.size(); ++k) {
      const double e = kSamples * SolidAngle(subs[k]) / omega;
      x2 += (count[k] - e) * (count[k] - e) / e;
    }
    const double p = ChiSquareSurvival(int(subs.size()) - 1, x2);
    std::printf("triangle of %.3g sr: chi-square %.1f over %zu bins, p = %.3f\n", omega, x2,
                subs.size(), p);
    EXPECT_GT(p, 0.01);
  }
}

}  // namespace
}  // namespace gonio::storage
