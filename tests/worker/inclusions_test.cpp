// Pigment spheres and coated-mica platelets (paper section 4): placement without overlap inside
// the layer (its roughness included, periodic images included), and the exact intersections the
// geometry refines Embree's candidates with.
#include "inclusions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "geometry.h"
#include "height_field.h"

namespace gonio::worker {
namespace {

constexpr double kTile = 400.0;

Vec3 MinImage(Vec3 d, double w) {
  d.x -= w * std::round(d.x / w);
  d.y -= w * std::round(d.y / w);
  return d;
}

proto::PigmentSpheres Spheres(double diameter, double fraction, double spread) {
  proto::PigmentSpheres s;
  s.set_diameter_um(diameter);
  s.set_diameter_spread(spread);
  s.set_index(2.0);
  s.set_volume_fraction(fraction);
  s.set_seed(3);
  return s;
}

TEST(SpherePlacementTest, NoOverlapInsideTheRoughLayerAtTheAskedVolumeFraction) {
  const HeightField top = HeightField::Gaussian(3.0, 20.0, kTile, 9);
  const LayerBounds layer{0.0, -200.0, &top, nullptr};
  absl::StatusOr<std::vector<SphereInclusion>> placed =
      PlaceSpheres(Spheres(30, 0.2, 0.1), layer, kTile, true, "layers[0].spheres");
  ASSERT_TRUE(placed.ok()) << placed.status();
  const std::vector<SphereInclusion>& s = *placed;
  double volume = 0.0, closest = 1e9;
  int straddling = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    volume += 4.0 / 3.0 * kPi * s[i].radius * s[i].radius * s[i].radius;
    for (size_t j = i + 1; j < s.size(); ++j) {
      const double gap =
          Length(MinImage(s[j].center - s[i].center, kTile)) - s[i].radius - s[j].radius;
      closest = std::min(closest, gap);
      ASSERT_GE(gap, kInclusionGapUm) << i << " " << j;
    }
    // Every point of the sphere lies below the rough top and above the flat bottom.
    for (int k = 0; k < 400; ++k) {
      const double u = (k + 0.5) / 400.0, phi = 2.4 * k;  // a spiral over the sphere
      const double z = 1.0 - 2.0 * u, r = std::sqrt(1.0 - z * z);
      const Vec3 p = s[i].center + Vec3(r * std::cos(phi), r * std::sin(phi), z) * s[i].radius;
      ASSERT_LT(p.z, top.HeightAt(p.x, p.y)) << i;
      ASSERT_GT(p.z, -200.0) << i;
    }
    if (s[i].center.x < s[i].radius || s[i].center.x > kTile - s[i].radius) ++straddling;
  }
  const double fraction = volume / (kTile * kTile * 200.0);
  EXPECT_NEAR(fraction, 0.2, 0.01);
  EXPECT_GT(straddling, 0);  // periodic: spheres cross the side walls
  std::printf(
      "%zu spheres (d 30 um, spread 0.1): volume fraction %.4f, closest gap %.3f um, "
      "%d straddle a side wall\n",
      s.size(), fraction, closest, straddling);
}

TEST(SpherePlacementTest, DeterministicAndRefusedWhenTheyCannotFit) {
  const LayerBounds layer{0.0, -100.0, nullptr, nullptr};
  absl::StatusOr<std::vector<SphereInclusion>> a =
      PlaceSpheres(Spheres(20, 0.1, 0), layer, kTile, true, "layers[0].spheres");
  absl::StatusOr<std::vector<SphereInclusion>> b =
      PlaceSpheres(Spheres(20, 0.1, 0), layer, kTile, true, "layers[0].spheres");
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->size(), b->size());
  for (size_t i = 0; i < a->size(); ++i) EXPECT_EQ((*a)[i].center, (*b)[i].center);
  // Random sequential addition jams near 0.38 of the volume: 0.55 cannot be placed.
  absl::StatusOr<std::vector<SphereInclusion>> jam =
      PlaceSpheres(Spheres(20, 0.55, 0), layer, 100.0, true, "layers[0].spheres");
  ASSERT_FALSE(jam.ok());
  EXPECT_EQ(jam.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(jam.status().message()).rfind("layers[0].spheres: ", 0), 0u);
}

bool InsideBox(const PlateletInclusion& p, const Vec3& w) {
  const Vec3 l = ToLocal(p, w - p.center);
  return std::abs(l.x) < p.half_width && std::abs(l.y) < p.half_width && l.z > p.z[0] &&
         l.z < p.z[3];
}

TEST(PlateletPlacementTest, NoOverlapTiltedInsideTheLayer) {
  proto::Platelets spec;
  spec.set_width_um(20);
  spec.set_coating_optical_thickness_nm(310);
  spec.set_coating_index(2.3);
  spec.set_mica_index(1.58);
  spec.set_mica_min_thickness_nm(10);
  spec.set_mica_max_thickness_nm(300);
  spec.set_tilt_sigma_deg(5);
  spec.set_count(300);
  spec.set_seed(4);
  const LayerBounds layer{0.0, -30.0, nullptr, nullptr};
  const std::vector<SphereInclusion> spheres = {{{100, 100, -15}, 8.0}};
  absl::StatusOr<std::vector<PlateletInclusion>> placed =
      PlacePlatelets(spec, layer, 200.0, true, spheres, "layers[0].platelets");
  ASSERT_TRUE(placed.ok()) << placed.status();
  const std::vector<PlateletInclusion>& p = *placed;
  ASSERT_EQ(p.size(), 300u);
  double tilt2 = 0.0, mica_lo = 1e9, mica_hi = 0.0;
  int pairs = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const double coat = p[i].z[1] - p[i].z[0], mica = p[i].z[2] - p[i].z[1];
    EXPECT_NEAR(coat, 0.310 / 2.3, 1e-12);
    EXPECT_NEAR(p[i].z[3] - p[i].z[2], coat, 1e-12);
    mica_lo = std::min(mica_lo, mica);
    mica_hi = std::max(mica_hi, mica);
    tilt2 += std::pow(Degrees(std::acos(p[i].n.z)), 2);
    EXPECT_NEAR(Dot(p[i].u, p[i].v), 0.0, 1e-12);
    EXPECT_NEAR(Dot(p[i].u, p[i].n), 0.0, 1e-12);
    // Corners inside the layer.
    for (int c = 0; c < 8; ++c) {
      const Vec3 l((c & 1) ? p[i].half_width : -p[i].half_width,
                   (c & 2) ? p[i].half_width : -p[i].half_width, (c & 4) ? p[i].z[3] : p[i].z[0]);
      const Vec3 w = p[i].center + ToWorld(p[i], l);
      ASSERT_LT(w.z, 0.0);
      ASSERT_GT(w.z, -30.0);
    }
    // No point of one platelet inside another (sampled on a 7 x 7 x 3 grid), nor in the sphere.
    for (size_t j = 0; j < p.size(); ++j) {
      const Vec3 d = MinImage(p[j].center - p[i].center, 200.0);
      if (j == i || Length(d) > 2 * std::sqrt(2.0) * 10.0 + 1.0) continue;
      ++pairs;
      PlateletInclusion other = p[j];
      other.center = p[i].center + d;
      for (int a = 0; a < 7; ++a) {
        for (int b = 0; b < 7; ++b) {
          for (int c = 0; c < 3; ++c) {
            const Vec3 l(p[i].half_width * (a / 3.0 - 1.0), p[i].half_width * (b / 3.0 - 1.0),
                         p[i].z[0] + (p[i].z[3] - p[i].z[0]) * c / 2.0);
            ASSERT_FALSE(InsideBox(other, p[i].center + ToWorld(p[i], l))) << i << " " << j;
          }
        }
      }
    }
    EXPECT_GT(Length(MinImage(p[i].center - spheres[0].center, 200.0)), 8.0);
  }
  // The tilt is the angle of two independent Gaussian tilts: its RMS is sqrt(2) sigma.
  const double rms_tilt = std::sqrt(tilt2 / p.size());
  EXPECT_NEAR(rms_tilt, std::sqrt(2.0) * 5.0, 0.8);
  EXPECT_LT(mica_lo, 0.05);
  EXPECT_GT(mica_hi, 0.26);
  EXPECT_GT(pairs, 100);
  std::printf(
      "300 platelets: RMS tilt %.2f deg (sqrt 2 x 5 = 7.07), mica %.0f-%.0f nm, %d close "
      "pairs checked\n",
      rms_tilt, 1000 * mica_lo, 1000 * mica_hi, pairs);
}

proto::Material SphereMaterial() {
  proto::Material m;
  m.set_tile_width_um(200);
  proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(100);
  proto::PigmentSpheres* s = l->mutable_spheres();
  s->set_diameter_um(20);
  s->set_index(2.0);
  s->set_volume_fraction(0.2);
  s->set_seed(8);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  return m;
}

// Exact in double through Embree: a ray from outside aimed at a sphere's centre enters at
// |o - c| - r, and from inside leaves after the full diameter.
TEST(ExactIntersectionTest, SpheresFromOutsideAndInside) {
  absl::StatusOr<std::unique_ptr<SampleGeometry>> g = SampleGeometry::Build(SphereMaterial());
  ASSERT_TRUE(g.ok()) << g.status();
  const std::vector<SphereSurface>& spheres = (*g)->spheres();
  ASSERT_GT(spheres.size(), 50u);
  double worst = 0.0;
  int checked = 0;
  for (size_t i = 0; i < spheres.size(); ++i) {
    const SphereInclusion& s = spheres[i].shape;
    if (s.center.x < 0 || s.center.x > 200 || s.center.y < 0 || s.center.y > 200) continue;
    // From 0.5 radius outside, along the outward normal towards the centre.
    const Vec3 d = Normalize(Vec3(0.3, -0.2, 0.9));
    Vec3 o = s.center - d * (1.05 * s.radius);
    if (o.x < 0 || o.x > 200 || o.y < 0 || o.y > 200) continue;
    const Event in = (*g)->Next(o, d, 1, -1);
    ASSERT_EQ(in.kind, Event::Kind::kSurface);
    ASSERT_EQ(in.surface, -1);  // a sphere, not a layer boundary
    ASSERT_GE(in.lower_instance, 0);
    worst = std::max(worst, std::abs(in.distance - 0.05 * s.radius));
    EXPECT_NEAR(Dot(in.normal, d), -1.0, 1e-12);
    const Event out = (*g)->Next(in.point, d, spheres[i].inside, in.lower_instance);
    ASSERT_EQ(out.kind, Event::Kind::kSurface);
    worst = std::max(worst, std::abs(out.distance - 2 * s.radius));
    EXPECT_EQ(out.upper, 1);
    ++checked;
  }
  EXPECT_GT(checked, 20);
  EXPECT_LT(worst, 1e-9);
  std::printf("spheres: %d entered and left, max distance error %.3g um\n", checked, worst);
}

TEST(ExactIntersectionTest, PlateletBoxEntryInDouble) {
  PlateletInclusion p;
  p.center = {1234.5, 876.25, -400.0};
  p.n = Normalize(Vec3(0.05, -0.03, 1.0));
  p.u = Normalize(Cross(p.n, Vec3(1, 0, 0)));
  p.v = Cross(p.n, p.u);
  p.half_width = 10;
  const double z[4] = {-0.2, -0.065, 0.065, 0.2};
  std::copy(z, z + 4, p.z);
  // Straight down the normal onto the top face from 3 um above it.
  double t;
  int axis, side;
  const Vec3 o = p.center + p.n * (0.2 + 3.0) + p.u * 2.0;
  ASSERT_TRUE(PlateletEntry(p, o, -p.n, &t, &axis, &side));
  EXPECT_NEAR(t, 3.0, 1e-12);
  EXPECT_EQ(axis, 2);
  EXPECT_EQ(side, 1);
  // Through the edge at x = +w/2, in the mica's height range.
  const Vec3 o2 = p.center + p.u * 15.0 + p.n * 0.01;
  ASSERT_TRUE(PlateletEntry(p, o2, -p.u, &t, &axis, &side));
  EXPECT_NEAR(t, 5.0, 1e-12);
  EXPECT_EQ(axis, 0);
  // Leaving the box (starting on its face, moving out) is not an entry.
  EXPECT_FALSE(PlateletEntry(p, p.center + p.n * 0.2, p.n, &t, &axis, &side));
}

}  // namespace
}  // namespace gonio::worker
