// Physics of the spectral renderer (issue 8), without the CLI: a white furnace, a Lambertian
// sphere against the closed-form irradiance of a small area light, determinism across thread
// counts, and the teapot's geometry.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gonio/render/renderer.h"
#include "gonio/render/scenes.h"
#include "render_test_util.h"

namespace gonio::render {
namespace {

constexpr int kBins = 8;

Scene OneSphere(std::shared_ptr<const Bsdf> material) {
  Scene s;
  proto::SamplingPlan plan;
  plan.set_wavelengths(kBins);
  s.bins = proto::WavelengthBins(proto::WithDefaults(plan));
  s.materials = {std::move(material)};
  Object o;
  o.kind = Object::Kind::kSphere;
  o.centre = {0, 0, 0};
  o.radius = 1;
  s.objects = {o};
  s.camera = {{0, -5, 0}, {0, 0, 0}, {0, 0, 1}, 30};
  return s;
}

// A white furnace: an ideal Lambertian of reflectance 1 in a uniform white environment of
// radiance 1 is invisible: every pixel equals the environment. Light sampling of the
// environment and sampling of the database's cells are combined by MIS, both unbiased, so each
// pixel's error must be within its own noise.
TEST(WhiteFurnace, LambertianOfAlbedoOneRendersAsTheEnvironment) {
  Scene s = OneSphere(
      testing::DatabaseMaterial(testing::LambertianSphere(1.0, kBins, 3, {0, 30, 60, 85})));
  s.environment = {Environment::Kind::kUniform, 1.0};
  RenderOptions o;
  o.width = 20, o.height = 20, o.spp = 8, o.seed = 7;
  absl::StatusOr<RenderedImage> img = Render(s, o);
  ASSERT_TRUE(img.ok()) << img.status();
  double sum = 0, worst_z = 0, worst = 0;
  int on_sphere = 0;
  for (int p = 0; p < o.width * o.height; ++p) {
    const double y = img->xyz[3 * p + 1], sigma = std::sqrt(img->y_variance[p]);
    sum += y;
    worst = std::max(worst, std::abs(y - 1));
    if (sigma > 0) {
      ++on_sphere;
      worst_z = std::max(worst_z, std::abs(y - 1) / sigma);
    }
    // The stated noise: 5 standard errors of the pixel's own samples, plus 1e-6 for rounding.
    EXPECT_LE(std::abs(y - 1), 5 * sigma + 1e-6) << "pixel " << p << " Y " << y;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(img->rgb[3 * p + c], 1.0, 5 * sigma + 2e-3) << "pixel " << p << " channel " << c;
    }
  }
  const double mean = sum / (o.width * o.height);
  std::printf(
      "white furnace: mean Y %.5f, worst |Y - 1| %.4f, worst z %.2f over %d pixels on "
      "the sphere\n",
      mean, worst, worst_z, on_sphere);
  EXPECT_GT(on_sphere, 50);
  EXPECT_NEAR(mean, 1.0, 0.01);
}

// Lambert's formula for the irradiance at `x` (normal n) from a uniformly emitting planar
// polygon of radiance L entirely above the tangent plane: E = L/2 sum_i beta_i (n . gamma_i),
// beta_i the angle the edge i subtends at x and gamma_i the unit normal of the plane through x
// and the edge (Arvo 1995, "Applications of irradiance tensors", eq. 2).
double PolygonIrradiance(const Vec3& x, const Vec3& n, const std::vector<Vec3>& poly, double L) {
  double sum = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec3 a = Normalize(poly[i] - x), b = Normalize(poly[(i + 1) % poly.size()] - x);
    const double beta = std::acos(std::clamp(Dot(a, b), -1.0, 1.0));
    sum += beta * Dot(n, Normalize(Cross(a, b)));
  }
  return L / 2 * std::abs(sum);
}

TEST(AnalyticImage, LambertianSphereUnderSmallLightMatchesClosedFormIrradiance) {
  constexpr double kRho = 0.5, kRadiance = 1200;
  Scene s = OneSphere(
      testing::DatabaseMaterial(testing::LambertianSphere(kRho, kBins, 3, {0, 30, 60, 85})));
  const Vec3 c(2.5, -2.5, 2.5), f = Normalize(-c);
  const Vec3 u = Normalize(Cross(f, Vec3(0, 0, 1))) * 0.2, v = Cross(f, u / 0.2) * 0.2;
  RectLight light;
  light.corner = c - (u + v) * 0.5;
  light.u = u, light.v = v;
  light.radiance.assign(kBins, kRadiance);
  ASSERT_GT(Dot(Cross(light.u, light.v), f), 0);
  s.lights = {light};
  const std::vector<Vec3> poly = {light.corner, light.corner + u, light.corner + u + v,
                                  light.corner + v};
  RenderOptions o;
  o.width = 24, o.height = 24, o.spp = 16, o.seed = 3;
  absl::StatusOr<RenderedImage> img = Render(s, o);
  ASSERT_TRUE(img.ok()) << img.status();

  // The sphere point seen through image position (x, y), if any.
  auto seen = [&](double x, double y, Vec3* p) {
    Vec3 org, d;
    CameraRay(s.camera, o.width, o.height, x, y, &org, &d);
    const double b = Dot(org, d), cc = Dot(org, org) - 1, disc = b * b - cc;
    if (disc < 0) return false;
    *p = org + d * (-b - std::sqrt(disc));
    return true;
  };
  auto fully_lit = [&](const Vec3& p) {
    for (const Vec3& q : poly) {
      if (Dot(q - p, p) <= 0) return false;
    }
    return true;
  };
  double err2 = 0, sum = 0, ratio = 0, var = 0, ratio_var = 0;
  int lit = 0;
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      Vec3 p, q;
      bool ok = seen(x + 0.5, y + 0.5, &p) && fully_lit(p);
      for (int k = 0; k < 4 && ok; ++k) ok = seen(x + (k & 1), y + (k >> 1), &q) && fully_lit(q);
      if (!ok) continue;  // the silhouette and the terminator mix in what the formula ignores
      const double expected = kRho / kPi * PolygonIrradiance(p, p, poly, 1.0);  // Y of flat 1
      const double got = img->xyz[3 * (size_t(y) * o.width + x) + 1] / kRadiance;
      err2 += (got - expected) * (got - expected);
      ratio += got / expected;
      var += img->y_variance[size_t(y) * o.width + x] / (kRadiance * kRadiance);
      ratio_var +=
          img->y_variance[size_t(y) * o.width + x] / (kRadiance * kRadiance * expected * expected);
      sum += expected;
      ++lit;
    }
  }
  ASSERT_GT(lit, 80);
  const double mean = sum / lit, rms = std::sqrt(err2 / lit);
  std::printf(
      "analytic image: %d lit pixels, mean %.5g, RMS error %.3g = %.3f%% of the mean "
      "(noise alone %.3f%%), mean ratio rendered / closed form %.4f +- %.4f (standard error)\n",
      lit, mean * kRadiance, rms * kRadiance, 100 * rms / mean, 100 * std::sqrt(var / lit) / mean,
      ratio / lit, std::sqrt(ratio_var) / lit);
  EXPECT_LT(rms / mean, 0.02);
  // Issue 30: the mean too, not only the RMS -- a uniform 1% bias must fail.
  const double se = std::sqrt(ratio_var) / lit;
  EXPECT_LT(se, 0.003) << "too noisy to see a 1% bias";
  EXPECT_NEAR(ratio / lit, 1.0, 3 * se);
}

TEST(Determinism, SameSeedSameImageWhateverTheThreads) {
  Scene s =
      OneSphere(testing::DatabaseMaterial(testing::LambertianSphere(0.7, kBins, 2, {0, 45, 85})));
  s.environment = {Environment::Kind::kSky, 1.0};
  RenderOptions o;
  o.width = 12, o.height = 10, o.spp = 3, o.seed = 11;
  o.threads = 1;
  absl::StatusOr<RenderedImage> a = Render(s, o);
  o.threads = 2;
  absl::StatusOr<RenderedImage> b = Render(s, o);
  o.seed = 12;
  absl::StatusOr<RenderedImage> c = Render(s, o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->xyz, b->xyz);
  EXPECT_NE(a->xyz, c->xyz);
}

TEST(Teapot, PatchesTessellateToAClosedishOutwardFacingMesh) {
  const Mesh m = TeapotMesh({0, 0, 0}, 1.0, 6);
  EXPECT_EQ(m.triangles.size(), 32u * 6 * 6 * 2);
  // The body's normals point away from the axis, the lid's up, as a teapot's should.
  int outward = 0, total = 0;
  double zmin = 1e9, zmax = -1e9;
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3& p = m.positions[i];
    zmin = std::min(zmin, p.z), zmax = std::max(zmax, p.z);
    if (std::abs(p.x) < 1.6 && std::abs(p.y) < 2.1 && p.z > 0.3 && p.z < 2.3) {
      ++total;
      outward += Dot(m.normals[i], Vec3(p.x, p.y, 0)) > 0;
    }
  }
  EXPECT_NEAR(zmin, 0.0, 1e-9);
  EXPECT_NEAR(zmax, 3.15, 1e-9);
  EXPECT_GT(outward, 0.95 * total) << outward << " of " << total;
}

}  // namespace
}  // namespace gonio::render
