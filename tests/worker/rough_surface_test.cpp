// Gaussian rough interfaces (paper 4.1, DESIGN.md): the generated height field has the specified
// RMS height and autocorrelation C(tau) = sigma^2 exp(-tau^2 / l^2), slopes of Beckmann
// roughness alpha = 2 sigma / l, is periodic on the tile and deterministic in its seed; the
// geometry intersects it exactly (double Moller-Trumbore on Embree's candidates).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "height_field.h"
#include "inclusions.h"

namespace gonio::worker {
namespace {

constexpr double kSigma = 3.0, kEll = 20.0, kTile = 2000.0;

// Normalized autocorrelation at a lag of `k` grid steps along x (axis 0) or y (axis 1).
double Correlation(const HeightField& f, int k, int axis) {
  const int n = f.n();
  double sum = 0.0, var = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double h = f.at(i, j);
      sum += h * (axis == 0 ? f.at(i + k, j) : f.at(i, j + k));
      var += h * h;
    }
  }
  return sum / var;
}

TEST(HeightFieldTest, RmsHeightAndCorrelationLengthMatchTheSpec) {
  const HeightField f = HeightField::Gaussian(kSigma, kEll, kTile, 1994);
  EXPECT_EQ(f.n(), 1024);
  EXPECT_LE(f.spacing(), kEll / 8);
  double sum = 0.0, sum2 = 0.0, within = 0.0;
  for (double h : f.heights()) {
    sum += h;
    sum2 += h * h;
    within += std::abs(h) < kSigma;
  }
  const double count = static_cast<double>(f.heights().size());
  EXPECT_NEAR(sum / count, 0.0, 1e-9);
  EXPECT_NEAR(std::sqrt(sum2 / count), kSigma, 1e-9);
  // Gaussian heights: 68.27% within one sigma.
  EXPECT_NEAR(within / count, 0.6827, 0.01);

  // C(tau) / sigma^2 = exp(-tau^2 / l^2) at several lags, and the length fitted from each.
  double worst_c = 0.0, worst_l = 0.0;
  for (double tau : {0.5 * kEll, kEll, 1.5 * kEll}) {
    const int k = static_cast<int>(std::lround(tau / f.spacing()));
    const double lag = k * f.spacing();
    for (int axis = 0; axis < 2; ++axis) {
      const double c = Correlation(f, k, axis), expected = std::exp(-lag * lag / (kEll * kEll));
      EXPECT_NEAR(c, expected, 0.03) << "lag " << lag << " axis " << axis;
      const double fitted = lag / std::sqrt(-std::log(c));
      EXPECT_NEAR(fitted, kEll, 0.03 * kEll) << "lag " << lag << " axis " << axis;
      worst_c = std::max(worst_c, std::abs(c - expected));
      worst_l = std::max(worst_l, std::abs(fitted / kEll - 1));
    }
  }
  std::printf(
      "height field 1024^2: RMS %.6f um, max |C/sigma^2 - exp(-tau^2/l^2)| = %.4f, "
      "fitted l within %.2f%%\n",
      std::sqrt(sum2 / count), worst_c, 100 * worst_l);
}

// Facet slopes: a Gaussian surface with this C has slope variance -C''(0) = 2 sigma^2 / l^2 per
// axis, i.e. Beckmann alpha = sqrt(2) x RMS slope = 2 sigma / l. Finite differences over a grid
// step of l / 10 see 2 (C(0) - C(h)) / h^2, 0.5% less.
TEST(HeightFieldTest, FacetSlopesHaveTheBeckmannRoughness) {
  const HeightField f = HeightField::Gaussian(kSigma, kEll, kTile, 7);
  const double h = f.spacing();
  double sx = 0.0, sy = 0.0;
  for (int i = 0; i < f.n(); ++i) {
    for (int j = 0; j < f.n(); ++j) {
      const double dx = (f.at(i + 1, j) - f.at(i, j)) / h, dy = (f.at(i, j + 1) - f.at(i, j)) / h;
      sx += dx * dx;
      sy += dy * dy;
    }
  }
  const double count = static_cast<double>(f.n()) * f.n();
  const double expected =
      2.0 * kSigma * kSigma * (1.0 - std::exp(-h * h / (kEll * kEll))) / (h * h);
  EXPECT_NEAR(sx / count, expected, 0.04 * expected);
  EXPECT_NEAR(sy / count, expected, 0.04 * expected);
  const double alpha = std::sqrt(0.5 * (sx + sy) / count) * std::sqrt(2.0);
  EXPECT_NEAR(alpha, 2 * kSigma / kEll, 0.03 * 2 * kSigma / kEll);
  std::printf("facet slopes: Beckmann alpha %.4f (2 sigma / l = %.4f)\n", alpha, 2 * kSigma / kEll);
}

// Periodic: across the tile's wall the surface continues as smoothly as anywhere inside (the
// height steps between neighbours across the seam have the interior's RMS), and the field at
// (x + w, y) is the field at (x, y).
TEST(HeightFieldTest, PeriodicAcrossTheTileWalls) {
  const HeightField f = HeightField::Gaussian(kSigma, kEll, kTile, 11);
  const int n = f.n();
  double seam = 0.0, inside = 0.0;
  for (int j = 0; j < n; ++j) {
    const double d_seam = f.heights()[static_cast<size_t>(n - 1) * n + j] - f.heights()[j];
    const double d_in = f.heights()[static_cast<size_t>(n / 2) * n + j] -
                        f.heights()[static_cast<size_t>(n / 2 - 1) * n + j];
    seam += d_seam * d_seam;
    inside += d_in * d_in;
  }
  EXPECT_NEAR(std::sqrt(seam / n), std::sqrt(inside / n), 0.15 * std::sqrt(inside / n));
  for (double x : {0.3, 517.2, 1999.9}) {
    EXPECT_NEAR(f.HeightAt(x + kTile, 40.0), f.HeightAt(x, 40.0), 1e-12);
    EXPECT_NEAR(f.HeightAt(x, 40.0 - kTile), f.HeightAt(x, 40.0), 1e-12);
  }
}

TEST(HeightFieldTest, DeterministicInTheSeed) {
  const HeightField a = HeightField::Gaussian(1.5, kEll, 400, 42);
  const HeightField b = HeightField::Gaussian(1.5, kEll, 400, 42);
  const HeightField c = HeightField::Gaussian(1.5, kEll, 400, 43);
  EXPECT_EQ(a.heights(), b.heights());
  EXPECT_NE(a.heights(), c.heights());
  // The same seed at another RMS height is the same surface scaled.
  const HeightField d = HeightField::Gaussian(3.0, kEll, 400, 42);
  EXPECT_NEAR(d.at(5, 9), 2.0 * a.at(5, 9), 1e-12);
}

TEST(ExactIntersectionTest, MollerTrumboreInDouble) {
  const Vec3 a(1000.0, 1000.0, -0.5), b(1002.0, 1000.0, 0.25), c(1000.0, 1002.0, 0.75);
  // A ray through a known point of the triangle: 0.2 of b and 0.3 of c.
  const Vec3 p = a * 0.5 + b * 0.2 + c * 0.3;
  const Vec3 d = Normalize(Vec3(0.1, -0.2, -1.0));
  const Vec3 o = p - d * 7.25;
  double t, b1, b2;
  ASSERT_TRUE(RayTriangle(o, d, a, b, c, 0.0, &t, &b1, &b2));
  EXPECT_NEAR(t, 7.25, 1e-12);
  EXPECT_NEAR(b1, 0.2, 1e-12);
  EXPECT_NEAR(b2, 0.3, 1e-12);
  EXPECT_FALSE(RayTriangle(o + Vec3(5, 0, 0), d, a, b, c, 0.0, &t, &b1, &b2));
}

proto::Material RoughMaterial(double tile) {
  proto::Material m;
  m.set_tile_width_um(tile);
  proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(100);
  l->mutable_top()->mutable_gaussian()->set_rms_height_um(kSigma);
  l->mutable_top()->mutable_gaussian()->set_correlation_length_um(kEll);
  l->mutable_top()->mutable_gaussian()->set_seed(5);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

// Through Embree (float candidates) and the double refinement, hits land on the exact
// triangulated surface, from above and from below, including right at the tile's walls.
TEST(ExactIntersectionTest, RoughSurfaceHitsAreExact) {
  absl::StatusOr<std::unique_ptr<SampleGeometry>> g = SampleGeometry::Build(RoughMaterial(200));
  ASSERT_TRUE(g.ok()) << g.status();
  const Surface& top = (*g)->surfaces()[0];
  ASSERT_NE(top.rough, nullptr);
  double worst = 0.0;
  int hits = 0;
  for (int k = 0; k < 2000; ++k) {
    const double x = 200.0 * ((k * 0.618034) - std::floor(k * 0.618034));
    const double y = k < 1000 ? 200.0 * ((k * 0.414214) - std::floor(k * 0.414214))
                              : (k % 2 ? 1e-9 : 200.0 - 1e-9);  // along the walls
    const Vec3 d = Normalize(Vec3(0.05 * std::sin(k), 0.05 * std::cos(k), -1.0));
    // From above, in the ambient (medium 0).
    Event down = (*g)->Next(Vec3(x, y, 30.0), d, 0, -1);
    while (down.kind == Event::Kind::kSide) down = (*g)->Next(down.point, d, 0, -1);
    ASSERT_EQ(down.kind, Event::Kind::kSurface) << k;
    EXPECT_EQ(down.surface, 0);
    const double z_exact = top.rough->HeightAt(down.point.x, down.point.y);
    worst = std::max(worst, std::abs(down.point.z - z_exact));
    EXPECT_GT(down.normal.z, 0.0);
    // From below, in the layer (medium 1), straight up through the same point.
    const Event up = (*g)->Next(Vec3(down.point.x, down.point.y, -50.0), Vec3(0, 0, 1), 1, -1);
    ASSERT_EQ(up.kind, Event::Kind::kSurface) << k;
    EXPECT_NEAR(up.point.z, z_exact, 1e-9);
    // A ray leaving the surface does not hit it again where it starts.
    const Event again = (*g)->Next(down.point, Vec3(0, 0, 1), 0, -1);
    EXPECT_NE(again.distance, 0.0);
    ++hits;
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_TRUE((*g)->status().ok());
  std::printf("rough surface: %d hits from above and below, max |z - exact| = %.3g um\n", hits,
              worst);
}

TEST(ExactIntersectionTest, LayerThinnerThanItsRoughnessIsRefused) {
  proto::Material m = RoughMaterial(200);
  m.mutable_layers(0)->set_thickness_um(10);  // 5 sigma = 15 um
  ASSERT_FALSE(proto::ValidateMaterial(m).ok());
  EXPECT_EQ(std::string(proto::ValidateMaterial(m).message()).rfind("layers[0].thickness_um", 0),
            0u);
}

}  // namespace
}  // namespace gonio::worker
