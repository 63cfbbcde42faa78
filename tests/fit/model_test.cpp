// Physics of the fitted model (client/fit/include/gonio/fit/microfacet.h) against closed forms
// and against the independent Walter et al. 2007 implementation the storage tests use
// (tests/storage/walter.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "gonio/fit/fit.h"
#include "gonio/fit/microfacet.h"
#include "walter.h"

namespace gonio::fit {
namespace {

Vec3 RandomUpper(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double z = 0.02 + 0.98 * u(rng), phi = 2 * kPi * u(rng);
  const double s = std::sqrt(1 - z * z);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// Eq. 20 with the Beckmann D and exact Smith G: the model equals the reference at random pairs
// (both are the same closed form, written independently), Fresnel included.
TEST(FitModel, BeckmannLobeEqualsWalterReference) {
  std::mt19937_64 rng(11);
  double worst = 0;
  int compared = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 i = RandomUpper(rng), o = RandomUpper(rng);
    const double alpha = 0.05 + 0.9 * (k % 17) / 16.0, n = 1.1 + 1.4 * (k % 13) / 12.0;
    const double ref = testing::WalterBrdf(i, o, alpha, n);
    const double f = SpecularBrdf(Distribution::kBeckmann, i, o, alpha, n);
    if (ref < 1e-12) {
      EXPECT_LT(f, 1e-12);
      continue;
    }
    worst = std::max(worst, std::abs(f / ref - 1));
    ++compared;
  }
  std::printf("compared %d pairs; worst relative difference %.3g\n", compared, worst);
  EXPECT_GT(compared, 15000);
  EXPECT_LT(worst, 1e-10);
  for (double c : {0.0, 0.2, 0.5, 0.9, 1.0}) {
    EXPECT_NEAR(DielectricFresnel(c, 1.3), testing::WalterFresnel(c, 1.3), 1e-14) << c;
  }
}

// Normalisation of both distributions, int D(h) cos theta_h dw_h = 1 (Walter eq. 4), and the
// Smith G1 of each against its own D: int G1(v, h) max(0, v.h) D(h) dw_h = v.n (the projected
// area of the visible microfacets equals that of the macrosurface; Heitz 2014 eq. 14). A
// midpoint rule over (psi, phi_h) with tan theta_h = alpha tan psi, psi in (0, pi/2): dense where
// the lobe is at any alpha, and reaching the horizon (GGX's tail is long).
double IntegrateOverNormals(Distribution d, double alpha, const Vec3* v) {
  const int nt = 2000, np = 360;
  double sum = 0;
  for (int a = 0; a < nt; ++a) {
    const double psi = (a + 0.5) * (kPi / 2) / nt, t = std::tan(psi);
    const double theta = std::atan(alpha * t);
    const double dtheta = alpha * (1 + t * t) / (1 + alpha * alpha * t * t) * (kPi / 2) / nt;
    const double c = std::cos(theta), s = std::sin(theta);
    for (int b = 0; b < np; ++b) {
      const double phi = 2 * kPi * (b + 0.5) / np;
      const Vec3 h(s * std::cos(phi), s * std::sin(phi), c);
      const double dw = s * dtheta * 2 * kPi / np;
      const double D = NormalDistribution(d, c, alpha);
      if (v == nullptr) {
        sum += D * c * dw;
      } else {
        sum += SmithG1(d, *v, h, alpha) * std::max(0.0, Dot(*v, h)) * D * dw;
      }
    }
  }
  return sum;
}

TEST(FitModel, DistributionsNormalisedAndSmithConsistent) {
  for (Distribution d : {Distribution::kBeckmann, Distribution::kGgx}) {
    for (double alpha : {0.05, 0.3, 0.8}) {
      const double norm = IntegrateOverNormals(d, alpha, nullptr);
      std::printf("%s alpha %.2f: int D cos = %.6f\n", DistributionName(d).c_str(), alpha, norm);
      EXPECT_NEAR(norm, 1.0, 1e-4) << DistributionName(d) << " alpha " << alpha;
      for (double theta : {0.0, 40.0, 70.0, 85.0}) {
        const Vec3 v = DirectionFromAngles(theta, 30.0);
        const double proj = IntegrateOverNormals(d, alpha, &v);
        std::printf("  theta_v %2.0f: int G1 <v,h> D / v.n = %.6f\n", theta, proj / v.z);
        EXPECT_NEAR(proj / v.z, 1.0, 1e-3)
            << DistributionName(d) << " alpha " << alpha << " theta_v " << theta;
      }
    }
  }
}

// The directional albedo (over microfacet normals) against a brute-force outgoing-direction
// quadrature of the reference BRDF times cos theta_o.
TEST(FitModel, SpecularAlbedoEqualsOutgoingQuadratureOfReference) {
  const double alpha = 0.3, n = 1.3;
  for (double theta_i : {0.0, 30.0, 60.0, 80.0}) {
    const Vec3 i = DirectionFromAngles(theta_i, 0.0);
    const int nt = 720, np = 720;
    double brute = 0;
    for (int a = 0; a < nt; ++a) {
      const double theta = (a + 0.5) * (kPi / 2) / nt;
      for (int b = 0; b < np; ++b) {
        const double phi = 2 * kPi * (b + 0.5) / np;
        const Vec3 o = DirectionFromAngles(Degrees(theta), Degrees(phi));
        brute += testing::WalterBrdf(i, o, alpha, n) * o.z * std::sin(theta) * (kPi / 2 / nt) *
                 (2 * kPi / np);
      }
    }
    const double a = SpecularAlbedo(Distribution::kBeckmann, i, alpha, n);
    std::printf("theta_i %2.0f: specular albedo %.6f, brute force %.6f\n", theta_i, a, brute);
    EXPECT_NEAR(a, brute, 1e-3 * brute) << theta_i;
  }
}

// A nearly smooth interface reflects the Fresnel reflectance of the macrosurface: as alpha -> 0
// the albedo tends to F(theta_i) (G1 -> 1), for both distributions.
TEST(FitModel, SmoothLimitAlbedoIsFresnel) {
  for (Distribution d : {Distribution::kBeckmann, Distribution::kGgx}) {
    for (double theta_i : {0.0, 30.0, 60.0}) {
      const Vec3 i = DirectionFromAngles(theta_i, 0.0);
      const double a = SpecularAlbedo(d, i, 0.005, 1.5);
      const double F = testing::WalterFresnel(i.z, 1.5);
      EXPECT_NEAR(a, F, 0.01 * F) << DistributionName(d) << " theta_i " << theta_i;
    }
  }
}

// The Lambertian part: rho / pi everywhere, integrating to rho.
TEST(FitModel, DiffuseTermIntegratesToItsAlbedo) {
  FitResult r;
  r.distribution = Distribution::kGgx;
  r.alpha = 0.4;
  r.eta = 1.01;  // nearly no specular reflection
  r.diffuse = {0.25, 0.5};
  const Vec3 i = DirectionFromAngles(20, 0);
  const std::vector<double> a = FitAlbedo(r, i);
  const double s = SpecularAlbedo(Distribution::kGgx, i, 0.4, 1.01);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_NEAR(a[0] - s, 0.25, 1e-12);
  EXPECT_NEAR(a[1] - s, 0.5, 1e-12);
  const std::vector<double> f = EvaluateFit(r, i, DirectionFromAngles(50, 90));
  EXPECT_NEAR(f[1] - f[0], 0.25 / kPi, 1e-12);
}

TEST(FitModel, ParsesModelNames) {
  EXPECT_EQ(*ParseDistribution("beckmann"), Distribution::kBeckmann);
  EXPECT_EQ(*ParseDistribution("GGX"), Distribution::kGgx);
  absl::StatusOr<Distribution> bad = ParseDistribution("phong");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("phong"), std::string::npos);
  EXPECT_NE(bad.status().message().find("beckmann, ggx"), std::string::npos);
}

}  // namespace
}  // namespace gonio::fit
