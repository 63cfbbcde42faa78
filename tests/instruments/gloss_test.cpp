// Gloss (ISO 2813): the aperture weights, and traced smooth and rough surfaces against Fresnel.
#include "gonio/instruments/gloss.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "traced.h"

namespace gonio {
namespace {

using instruments::GlossGeometry;
using instruments::StandardGlossGeometries;
using testing::FresnelR;

TEST(ApertureWeight, IsOneAboutTheMirrorAndIntegratesToTheReceptor) {
  for (const GlossGeometry& g : StandardGlossGeometries()) {
    EXPECT_DOUBLE_EQ(instruments::ApertureWeight(g, 0, 0), 1.0);
    // Convolving with the source keeps the receptor's area: the integral of the weight over
    // (alpha, beta) is the receptor's width times its height.
    double sum = 0;
    const double h = 0.005;
    for (double a = -10; a < 10; a += h) {
      for (double b = -10; b < 10; b += h)
        sum += instruments::ApertureWeight(g, a + h / 2, b + h / 2);
    }
    EXPECT_NEAR(sum * h * h, g.receptor_in_plane_deg * g.receptor_perpendicular_deg, 1e-3);
    EXPECT_EQ(instruments::ApertureWeight(g, 0.5 * (g.receptor_in_plane_deg + 0.76), 0), 0.0);
  }
}

TEST(StandardGlossGeometries, AreIso2813Table1s) {
  const std::vector<GlossGeometry>& g = StandardGlossGeometries();
  ASSERT_EQ(g.size(), 3u);
  const double expected[3][5] = {
      {20, 0.75, 2.5, 1.80, 3.6}, {60, 0.75, 2.5, 4.4, 11.7}, {85, 0.75, 2.5, 4.0, 6.0}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(g[i].theta_deg, expected[i][0]);
    EXPECT_EQ(g[i].source_in_plane_deg, expected[i][1]);
    EXPECT_EQ(g[i].source_perpendicular_deg, expected[i][2]);
    EXPECT_EQ(g[i].receptor_in_plane_deg, expected[i][3]);
    EXPECT_EQ(g[i].receptor_perpendicular_deg, expected[i][4]);
  }
}

TEST(MirrorApertureReflectance, IsFresnel) {
  for (const GlossGeometry& g : StandardGlossGeometries()) {
    EXPECT_NEAR(instruments::MirrorApertureReflectance(1.567, g), FresnelR(1.567, g.theta_deg),
                1e-12);
  }
}

class GlossTraced : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

TEST_F(GlossTraced, BlackGlassReads100AndN15ReadsItsFresnelRatio) {
  auto glass =
      testing::Traced(dir_, testing::BlackHalfSpace(dir_, "glass", 1.567), "20,60,85", "500");
  auto n15 = testing::Traced(dir_, testing::BlackHalfSpace(dir_, "n15", 1.5), "20,60,85", "500");
  ASSERT_TRUE(glass && n15);
  for (const GlossGeometry& g : StandardGlossGeometries()) {
    absl::StatusOr<double> gu = instruments::Gloss(*glass, g, 4096);
    ASSERT_TRUE(gu.ok()) << gu.status();
    EXPECT_NEAR(*gu, 100.0, 0.5) << g.theta_deg;
    absl::StatusOr<double> gu15 = instruments::Gloss(*n15, g, 4096);
    ASSERT_TRUE(gu15.ok()) << gu15.status();
    const double expected = 100 * FresnelR(1.5, g.theta_deg) / FresnelR(1.567, g.theta_deg);
    EXPECT_NEAR(*gu15, expected, 0.5) << g.theta_deg;
    if (g.theta_deg == 60) {
      EXPECT_NEAR(expected, 89.1, 0.05);  // the figure, from the closed form
      EXPECT_NEAR(*gu15, 89.1, 0.5);
    }
  }
}

TEST_F(GlossTraced, RoughInterfacesReadLessInTheOrderOfTheirRoughness) {
  auto r15 = testing::Traced(dir_, "rough-interface-1.5", "20,60,85", "3000");
  auto r3 = testing::Traced(dir_, "rough-interface-3", "20,60,85", "3000");
  auto r6 = testing::Traced(dir_, "rough-interface-6", "20,60,85", "3000");
  ASSERT_TRUE(r15 && r3 && r6);
  for (const GlossGeometry& g : StandardGlossGeometries()) {
    const double a = *instruments::Gloss(*r15, g, 1 << 16);
    const double b = *instruments::Gloss(*r3, g, 1 << 16);
    const double c = *instruments::Gloss(*r6, g, 1 << 16);
    // A smooth interface of the matrix's index 1.3 would read 100 R(1.3) / R(1.567).
    const double smooth = 100 * FresnelR(1.3, g.theta_deg) / FresnelR(1.567, g.theta_deg);
    EXPECT_GT(smooth, a) << g.theta_deg;
    EXPECT_GT(a, b) << g.theta_deg;
    EXPECT_GT(b, c) << g.theta_deg;
    EXPECT_GT(c, 0.0) << g.theta_deg;
  }
}

// An ideal Lambertian of reflectance rho: the receptor collects (rho / pi) times the integral of
// the aperture weight times cos(theta_o) over solid angle, here with ISO 2813's 60 degree sizes
// written out (source 0.75 x 2.5, receptor 4.4 x 11.7) so a wrong aperture in the code fails.
TEST_F(GlossTraced, LambertianReadsItsApertureIntegral) {
  const std::string m = testing::Lambertian(dir_, "lambert", 0.5);
  auto q = testing::Traced(dir_, m, "60", "20000");
  ASSERT_TRUE(q);
  auto overlap = [](double s, double w, double x) {
    const double lo = std::max(-s / 2, x - w / 2), hi = std::min(s / 2, x + w / 2);
    return hi > lo ? (hi - lo) / s : 0.0;
  };
  const double d = M_PI / 180, h = 0.01;
  double integral = 0;  // over (alpha, beta) in degrees; d omega = cos(beta) d alpha d beta
  for (double a = -3; a < 3; a += h) {
    for (double b = -8; b < 8; b += h) {
      const double al = a + h / 2, be = b + h / 2;
      integral += overlap(0.75, 4.4, al) * overlap(2.5, 11.7, be) * std::cos((60 + al) * d) *
                  std::cos(be * d) * std::cos(be * d) * h * h * d * d;
    }
  }
  const double expected = 100 * (0.5 / M_PI) * integral / FresnelR(1.567, 60);
  absl::StatusOr<double> gu = instruments::Gloss(*q, StandardGlossGeometries()[1], 1 << 19);
  ASSERT_TRUE(gu.ok()) << gu.status();
  std::printf("Lambertian 0.5 at 60: %.4f GU, closed form %.4f\n", *gu, expected);
  EXPECT_NEAR(*gu / expected, 1.0, 0.03);  // 0.1% achieved (importance sampling, 2^19)
}

TEST_F(GlossTraced, NeedsTheGeometrysIncidentAngle) {
  auto glass = testing::Traced(dir_, testing::BlackHalfSpace(dir_, "glass", 1.567), "0,30", "100");
  ASSERT_TRUE(glass);
  absl::StatusOr<double> gu = instruments::Gloss(*glass, StandardGlossGeometries()[1], 64);
  EXPECT_EQ(gu.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(gu.status().message().find("theta 60"), std::string::npos) << gu.status();
}

}  // namespace
}  // namespace gonio
