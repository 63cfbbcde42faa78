// A single interface against the Fresnel equations (paper 2.1, eqs. 3-4).
#include "gonio/worker/optics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "gonio/storage/vec3.h"

namespace gonio::worker {
namespace {

// Textbook reflectances for real cos_t (Born and Wolf 1.5.3).
double Rs(double n1, double n2, double ci) {
  const double st = n1 / n2 * std::sqrt(1 - ci * ci), ct = std::sqrt(1 - st * st);
  const double r = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  return r * r;
}

TEST(FresnelTest, PowerIsConservedForBothPolarizations) {
  for (auto [n1, n2] :
       {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 2.3}, std::pair{2.3, 1.33}}) {
    for (double deg = 0; deg < 90; deg += 0.5) {
      const double ci = std::cos(Radians(deg));
      const Fresnel f = FresnelCoefficients(n1, n2, ci);
      if (f.total_internal_reflection) continue;
      EXPECT_NEAR(std::norm(f.rs) + std::norm(f.ts_power), 1.0, 1e-12) << n1 << " " << deg;
      EXPECT_NEAR(std::norm(f.rp) + std::norm(f.tp_power), 1.0, 1e-12) << n1 << " " << deg;
      EXPECT_NEAR(std::norm(f.rs), Rs(n1, n2, ci), 1e-12);
      // Stokes relation t = 1 + r (s) and the real-valued coefficients below the critical angle.
      EXPECT_NEAR(std::abs(f.ts - (1.0 + f.rs)), 0.0, 1e-12);
      EXPECT_EQ(f.rs.imag(), 0.0);
    }
  }
}

TEST(FresnelTest, NormalIncidence) {
  const Fresnel f = FresnelCoefficients(1.0, 1.5, 1.0);
  EXPECT_NEAR(f.rs.real(), -0.2, 1e-15);
  EXPECT_NEAR(f.rp.real(), 0.2, 1e-15);  // p = s x d flips with d: same physical field as r_s
  EXPECT_NEAR(std::norm(f.ts_power), 0.96, 1e-15);
}

TEST(FresnelTest, BrewsterAngleHasNoPReflection) {
  for (auto [n1, n2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 2.3}}) {
    const double theta_b = std::atan(n2 / n1);  // tan(theta_B) = n2 / n1
    const Fresnel f = FresnelCoefficients(n1, n2, std::cos(theta_b));
    EXPECT_LT(std::abs(f.rp), 1e-12) << n1 << " -> " << n2;
    EXPECT_GT(std::abs(f.rs), 0.1);
    EXPECT_FALSE(f.total_internal_reflection);
  }
}

TEST(FresnelTest, TotalInternalReflectionPhasesMatchEquations3And4) {
  for (auto [n1, n2] : {std::pair{1.5, 1.0}, std::pair{2.3, 1.0}, std::pair{1.33, 1.0}}) {
    const double critical = std::asin(n2 / n1);
    for (double theta = critical + 1e-3; theta < kPi / 2; theta += 0.01) {
      const double ci = std::cos(theta), si = std::sin(theta), n = n2 / n1;
      const Fresnel f = FresnelCoefficients(n1, n2, ci);
      ASSERT_TRUE(f.total_internal_reflection);
      EXPECT_NEAR(std::abs(f.rs), 1.0, 1e-12);
      EXPECT_NEAR(std::abs(f.rp), 1.0, 1e-12);
      EXPECT_EQ(std::abs(f.ts_power), 0.0);
      EXPECT_EQ(std::abs(f.tp_power), 0.0);
      EXPECT_GT(f.cos_t.imag(), 0.0);  // +i q: evanescent decay under exp(+i k P)
      const double root = std::sqrt(si * si - n * n);
      const double delta_s = -2.0 * std::atan(root / ci);            // eq. 3
      const double delta_p = -2.0 * std::atan(root / (n * n * ci));  // eq. 4
      EXPECT_NEAR(std::arg(f.rs), delta_s, 1e-12) << theta;
      EXPECT_NEAR(std::arg(f.rp), delta_p, 1e-12) << theta;
    }
  }
}

}  // namespace
}  // namespace gonio::worker
