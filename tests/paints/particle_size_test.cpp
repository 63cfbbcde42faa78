// Physics: particle size (paper 4.1, Figure 7). The paint-particle presets are one paint scaled
// as a whole (spheres of 80, 40, 20 and 10 um, the tile and the depth with them, alpha(lambda)
// unchanged), so in units of the sphere diameter only alpha * d shrinks: smaller spheres absorb
// less per scattering event and the paint desaturates. Measured as the CIELAB chroma C*ab under
// D65 (client/colour) of the directional-hemispherical reflectance at normal incidence, traced
// with the real tracer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "colour.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

constexpr uint64_t kRays = 3000;  // per half; two independent halves per paint

struct Measured {
  double chroma = 0, lightness = 0;
  double noise = 0;  // standard error of chroma, from the two halves: |C1 - C2| / 2
};

Measured MeasureChroma(const std::string& name) {
  Measured out;
  absl::StatusOr<proto::Material> m = Preset(name);
  EXPECT_TRUE(m.ok()) << name << ": " << m.status();
  if (!m.ok()) return out;
  const proto::SamplingPlan plan = OnePlan(0.0, kRays, 20);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  std::vector<double> sum(bins.size(), 0.0);
  std::vector<double> half_chroma;
  const double start = Now();
  for (uint32_t task = 0; task < 2; ++task) {
    absl::StatusOr<proto::CaptureTree> tree = Trace(*m, plan, 2, task);
    EXPECT_TRUE(tree.ok()) << name << ": " << tree.status();
    if (!tree.ok()) return out;
    absl::StatusOr<std::vector<double>> r = Reflectance(*m, plan, *tree);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) return out;
    absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(bins, *r);
    EXPECT_TRUE(lab.ok()) << lab.status();
    half_chroma.push_back(lab.ok() ? lab->Chroma() : 0.0);
    for (size_t b = 0; b < bins.size(); ++b) sum[b] += 0.5 * (*r)[b];
  }
  absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(bins, sum);
  EXPECT_TRUE(lab.ok()) << lab.status();
  if (!lab.ok()) return out;
  out.chroma = lab->Chroma();
  out.lightness = lab->l;
  out.noise = std::abs(half_chroma[0] - half_chroma[1]) / 2.0;
  std::printf("%s: %.1f s; L* %.2f a* %.2f b* %.2f C* %.2f (halves %.2f, %.2f)\n  R:", name.c_str(),
              SecondsSince(start), lab->l, lab->a, lab->b, out.chroma, half_chroma[0],
              half_chroma[1]);
  for (size_t b = 0; b < bins.size(); b += 2) std::printf(" %.0f:%.3f", bins[b].center_nm, sum[b]);
  std::printf("\n");
  return out;
}

// C* comes out at about 38, 32, 24 and 15 for 80, 40, 20 and 10 um: steps of 5.7-8.7 against a
// standard error of C* below 0.4 at 2 x 3000 rays per paint (from the two halves), > 10 sigma.
TEST(ParticleSize, ChromaFallsMonotonicallyFrom80To10Micrometres) {
  std::vector<Measured> series;
  for (const std::string name :
       {"paint-particle-80", "paint-particle-40", "paint-particle-20", "paint-particle-10"}) {
    series.push_back(MeasureChroma(name));
  }
  ASSERT_EQ(series.size(), 4u);
  for (size_t k = 1; k < series.size(); ++k) {
    const double gap = series[k - 1].chroma - series[k].chroma;
    const double sigma = std::hypot(series[k - 1].noise, series[k].noise);
    std::printf("step %zu: C* falls by %.2f (noise estimate %.2f)\n", k, gap, sigma);
    EXPECT_GT(series[k - 1].chroma, series[k].chroma) << "step " << k;
    // Issue 10 item 6: each step beyond 5 sigma of its own noise, not merely downwards.
    EXPECT_GT(sigma, 0.0) << "step " << k;
    EXPECT_GT(gap, 5.0 * sigma) << "step " << k;
  }
}

}  // namespace
}  // namespace gonio::paints
