// Rendering to a quality target (issue 30): `RenderOptions::noise_target` stops when the noise
// estimate is at most the target, the estimate is honest against a closed form, a simpler scene
// stops earlier, and the speckle measure reads noise and not flat regions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "gonio/render/renderer.h"
#include "render_test_util.h"

namespace gonio::render {
namespace {

constexpr int kBins = 8;

Scene OneSphere(double rho) {
  Scene s;
  proto::SamplingPlan plan;
  plan.set_wavelengths(kBins);
  s.bins = proto::WavelengthBins(proto::WithDefaults(plan));
  s.materials = {
      testing::DatabaseMaterial(testing::LambertianSphere(rho, kBins, 3, {0, 30, 60, 85}))};
  Object o;
  o.kind = Object::Kind::kSphere;
  o.radius = 1;
  s.objects = {o};
  s.camera = {{0, -5, 0}, {0, 0, 0}, {0, 0, 1}, 30};
  return s;
}

// The white furnace (a Lambertian of albedo 1 in a uniform environment of radiance 1: every
// pixel is exactly 1) rendered to a target: the estimate is at most the target, and the
// estimate is honest: the true mean |Y - 1| of the sphere's pixels is what a Gaussian of the
// estimated standard errors gives (sqrt(2/pi) of them), within 25%, and below the target.
TEST(NoiseTarget, FurnaceReachesTheTargetAndTheEstimateIsHonest) {  // 0.3%
  Scene s = OneSphere(1.0);
  s.environment = {Environment::Kind::kUniform, 1.0};
  RenderOptions o;
  o.width = 32, o.height = 32, o.spp = 2, o.seed = 5;
  o.noise_target = 0.003;
  int reports = 0;
  o.pass_report = [&](const PassReport& r) {
    ++reports;
    EXPECT_EQ(r.pass, reports);
  };
  absl::StatusOr<RenderedImage> img = Render(s, o);
  ASSERT_TRUE(img.ok()) << img.status();
  double err = 0, se = 0;
  int lit = 0;
  for (size_t p = 0; p < img->y_variance.size(); ++p) {
    if (img->object[p] != 0) continue;
    err += std::abs(img->xyz[3 * p + 1] - 1.0);
    se += std::sqrt(img->y_variance[p]);
    ++lit;
  }
  std::printf(
      "furnace to 0.3%%: %d passes, %.1f paths per pixel, noise estimate %.4f, true mean |Y - 1| "
      "%.4f, sqrt(2/pi) x mean standard error %.4f\n",
      img->passes, double(img->paths) / (32 * 32), img->noise, err / lit,
      std::sqrt(2 / kPi) * se / lit);
  EXPECT_TRUE(img->reached_target);
  EXPECT_LE(img->noise, o.noise_target);
  EXPECT_GT(img->passes, 1);
  EXPECT_EQ(reports, img->passes);
  EXPECT_GT(lit, 400);
  EXPECT_NEAR(err / lit, std::sqrt(2 / kPi) * se / lit, 0.25 * std::sqrt(2 / kPi) * se / lit);
  EXPECT_LE(err / lit, o.noise_target);  // the estimate counts the sphere's pixels only
}

// The same target on a harder scene (a grey sphere under a small area light and a dim sky: light
// sampling of a small source, shadowed rim) takes more paths than on the furnace, and still
// reaches it; with the target off, `spp` paths are traced once.
TEST(NoiseTarget, HarderSceneTakesMorePathsAndASimplerOneStopsEarlier) {
  Scene simple = OneSphere(1.0);
  simple.environment = {Environment::Kind::kUniform, 1.0};
  Scene hard = OneSphere(0.5);
  hard.environment = {Environment::Kind::kSky, 0.2};
  RectLight light;
  light.corner = {2.0, -2.4, 2.0};
  light.u = {0.3, 0, 0}, light.v = {0, 0.3, 0.1};
  light.radiance.assign(kBins, 300);
  if (Dot(Cross(light.u, light.v), Vec3(0, 0, 0) - light.corner) < 0) std::swap(light.u, light.v);
  hard.lights = {light};
  RenderOptions o;
  o.width = 32, o.height = 32, o.spp = 2, o.seed = 9;
  o.noise_target = 0.02;
  absl::StatusOr<RenderedImage> a = Render(simple, o);
  absl::StatusOr<RenderedImage> b = Render(hard, o);
  ASSERT_TRUE(a.ok() && b.ok());
  std::printf(
      "to 2%%: furnace %d passes %.1f spp (noise %.4f); lit sphere %d passes %.1f spp "
      "(noise %.4f, speckle %.4f)\n",
      a->passes, double(a->paths) / 1024, a->noise, b->passes, double(b->paths) / 1024, b->noise,
      Speckle(*b));
  EXPECT_TRUE(a->reached_target);
  EXPECT_TRUE(b->reached_target);
  EXPECT_LE(b->noise, 0.02);
  EXPECT_LT(a->paths, b->paths / 2);
  EXPECT_LT(a->passes, b->passes);
  // Adaptive: the hard scene's pixels did not all get the same paths.
  uint32_t lo = UINT32_MAX, hi = 0;
  for (size_t p = 0; p < b->spp.size(); ++p) {
    if (b->object[p] != 0) continue;
    lo = std::min(lo, b->spp[p]), hi = std::max(hi, b->spp[p]);
  }
  std::printf("lit sphere: %u to %u paths per pixel on the sphere\n", lo, hi);
  EXPECT_GT(hi, 2 * lo);

  o.noise_target = 0;
  absl::StatusOr<RenderedImage> fixed = Render(hard, o);
  ASSERT_TRUE(fixed.ok());
  EXPECT_EQ(fixed->passes, 1);
  EXPECT_EQ(fixed->paths, uint64_t(2 * 32 * 32));
}

// A capped render says it did not reach the target.
TEST(NoiseTarget, MaxSppStopsShortAndSaysSo) {
  Scene s = OneSphere(1.0);
  s.environment = {Environment::Kind::kSky, 1.0};
  RenderOptions o;
  o.width = 16, o.height = 16, o.spp = 2, o.seed = 3;
  o.noise_target = 1e-5;
  o.max_spp = 16;
  absl::StatusOr<RenderedImage> img = Render(s, o);
  ASSERT_TRUE(img.ok());
  EXPECT_FALSE(img->reached_target);
  for (uint32_t n : img->spp) EXPECT_LE(n, 16u);
}

// Speckle: 0 on a flat image and on a smooth ramp; on a flat image with Gaussian noise of
// relative sigma, 0.726 sigma (E|X_5 - median(X_1..X_9)| for iid standard Gaussians, by a
// Monte Carlo of 400,000 windows with numpy); the dark background is not counted.
TEST(Speckle, ReadsNoiseNotStructure) {
  const int w = 64, h = 48;
  std::vector<double> flat(w * h, 0.0), ramp(w * h, 0.0), noisy(w * h, 0.0);
  std::mt19937 gen(1);
  std::normal_distribution<double> g(0, 0.05);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool object = x >= 8 && x < 56;  // a dark background either side
      flat[y * w + x] = object ? 0.5 : 0.0;
      ramp[y * w + x] = object ? 0.2 + 0.01 * x : 0.0;
      noisy[y * w + x] = object ? 0.5 * (1 + g(gen)) : 0.0;
    }
  }
  EXPECT_LT(Speckle(flat, w, h), 0.02);  // only the object's two edges
  EXPECT_LT(Speckle(ramp, w, h), 0.02);
  const double s = Speckle(noisy, w, h);
  std::printf("speckle of 5%% Gaussian noise: %.4f\n", s);
  EXPECT_NEAR(s, 0.726 * 0.05, 0.002);  // 36,000 pixels: the mean's noise is ~1e-4
}

}  // namespace
}  // namespace gonio::render
