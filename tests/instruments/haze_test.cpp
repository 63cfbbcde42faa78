// Reflection haze (ASTM E430 Method B, gloss.h): a mirror reads none, an ideal Lambertian reads
// its window integral, and a slightly rough interface reads Walter's microfacet BRDF integrated
// over the same windows; D4039's index is the two gloss readings' difference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../storage/walter.h"
#include "gonio/instruments/gloss.h"
#include "gonio/instruments/measure.h"
#include "traced.h"

namespace gonio {
namespace {

constexpr double kD = M_PI / 180;
using testing::FresnelR;

// The E430 Method B windows written out (not read from the code under test): 20 degrees, centres
// 1.9 degrees either side of the mirror, slit 0.44 x 3.6 degrees, source 0.75 x 2.5.
// `f(direction)` is the BRDF at the outgoing direction for light from (20, phi 0); the result is
// the haze in HU against black glass of 1.567, by a midpoint rule finer than the code's.
template <typename F>
double HazeOf(F f) {
  auto overlap = [](double s, double w, double x) {
    const double lo = std::max(-s / 2, x - w / 2), hi = std::min(s / 2, x + w / 2);
    return hi > lo ? (hi - lo) / s : 0.0;
  };
  const double h = 0.005;
  double sum = 0;
  for (double offset : {-1.9, 1.9}) {
    for (double a = -0.6; a < 0.6; a += h) {
      for (double b = -3.05; b < 3.05; b += h) {
        const double al = a + h / 2, be = b + h / 2,
                     w = overlap(0.75, 0.44, al) * overlap(2.5, 3.6, be);
        if (w <= 0) continue;
        const double polar = (20 + offset + al) * kD, cb = std::cos(be * kD);
        const Vec3 d(-std::sin(polar) * cb, std::sin(be * kD), std::cos(polar) * cb);
        sum += 0.5 * w * f(d) * d.z * cb * h * h * kD * kD;
      }
    }
  }
  return 100 * sum / (FresnelR(1.567, 20) * overlap(0.75, 0.44, 0));
}

// A black dielectric of index 1.5 under a Gaussian rough top of Beckmann roughness
// alpha = 2 rms / l (DESIGN.md), l = 20 um.
std::string RoughBlack(const testing::TempDir& dir, const std::string& name, double rms_um) {
  return dir.Write(name + ".textproto",
                   "name: \"" + name +
                       "\"\nambient_index: 1.0\ntile_width_um: 1000\nlayers { name: \"top\" index: "
                       "1.5 thickness_um: 100 top { gaussian { rms_height_um: " +
                       std::to_string(rms_um) +
                       " correlation_length_um: 20 seed: 7 } } }\nbacking { kind: BLACK index: "
                       "1.5 }\n");
}

class Haze : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

TEST_F(Haze, MirrorReadsNoneAndD4039IsTheGlossDifference) {
  auto glass =
      testing::Traced(dir_, testing::BlackHalfSpace(dir_, "glass", 1.567), "20,60,85", "500");
  ASSERT_TRUE(glass);
  absl::StatusOr<double> h = instruments::Haze(*glass);
  ASSERT_TRUE(h.ok()) << h.status();
  std::printf("black glass: %.3g HU\n", *h);
  EXPECT_LT(std::abs(*h), 0.01);
  instruments::MeasureOptions o;
  o.multiangle = o.specular = false;
  absl::StatusOr<instruments::Readings> r = instruments::Measure(*glass, o);
  ASSERT_TRUE(r.ok() && r->haze && r->haze->d4039) << r.status();
  EXPECT_DOUBLE_EQ(*r->haze->d4039, r->gloss.at("60") - r->gloss.at("20"));
  EXPECT_NEAR(*r->haze->d4039, 0.0, 1.0);  // both read 100 +- 0.5
  EXPECT_EQ(r->haze->e430_20, *h);
}

TEST_F(Haze, LambertianReadsItsWindowIntegral) {
  const std::string m = testing::Lambertian(dir_, "lambert", 0.5);
  auto q = testing::Traced(dir_, m, "20", "20000");
  ASSERT_TRUE(q);
  const double expected = HazeOf([](const Vec3&) { return 0.5 / M_PI; });
  absl::StatusOr<double> h = instruments::Haze(*q);
  ASSERT_TRUE(h.ok()) << h.status();
  std::printf("Lambertian 0.5: %.4f HU, closed form %.4f\n", *h, expected);
  EXPECT_NEAR(*h / expected, 1.0, 0.03);
}

// Haze is a measure of high-gloss finishes: it rises from a mirror's 0 as the lobe widens
// towards the windows 1.9 degrees off the mirror (alpha 0.01, 0.02), then falls once the lobe is
// much wider than that and spreads its flux beyond them (alpha 0.04).
TEST_F(Haze, SlightlyRoughInterfaceReadsWaltersHalo) {
  const double rms[] = {0.1, 0.2, 0.4};  // um, l 20: alpha 0.01, 0.02, 0.04
  std::vector<double> haze;
  for (double s : rms) {
    auto q = testing::Traced(dir_, RoughBlack(dir_, "rough" + std::to_string(int(s * 100)), s),
                             "20", "20000");
    ASSERT_TRUE(q);
    const double alpha = 2 * s / 20;
    const Vec3 in(std::sin(20 * kD), 0, std::cos(20 * kD));
    const double expected =
        HazeOf([&](const Vec3& d) { return testing::WalterBrdf(in, d, alpha, 1.5); });
    absl::StatusOr<double> h = instruments::Haze(*q);
    ASSERT_TRUE(h.ok()) << h.status();
    std::printf("rough black, alpha %.2f: %.3f HU, Walter %.3f (ratio %.4f)\n", alpha, *h, expected,
                *h / expected);
    EXPECT_NEAR(*h / expected, 1.0, 0.04) << alpha;  // 1% achieved at alpha 0.02 and 0.04
    haze.push_back(*h);
  }
  EXPECT_GT(haze[0], 0.5);
  EXPECT_GT(haze[1], haze[0]);
  EXPECT_LT(haze[2], haze[1]);
}

}  // namespace
}  // namespace gonio
