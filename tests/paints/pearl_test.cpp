// Physics: the pearl of Figure 13 (paper 4.2). Coated-mica platelets with a 122 nm TiO2 coating
// reflect "approximately 30 to 40 percent" across the spectrum; issue 4 asks for a
// directional-hemispherical reflectance at normal incidence between 0.25 and 0.45 in every bin of
// 380-780 nm, traced with the real tracer through the platelets' thin layers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "paint_util.h"

namespace gonio::paints {
namespace {

TEST(Pearl, NormalIncidenceReflectanceIsBetweenQuarterAndNearlyHalf) {
  absl::StatusOr<proto::Material> m = Preset("pearl");
  ASSERT_TRUE(m.ok()) << m.status();
  const uint64_t rays = 8000;
  const proto::SamplingPlan plan = OnePlan(0.0, rays, 20);
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> tree = Trace(*m, plan);
  ASSERT_TRUE(tree.ok()) << tree.status();
  absl::StatusOr<std::vector<double>> r = Reflectance(*m, plan, *tree);
  ASSERT_TRUE(r.ok()) << r.status();
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  std::printf("pearl: %llu rays in %.1f s\n", static_cast<unsigned long long>(rays),
              SecondsSince(start));
  // Each incident ray returns between 0 and 1 of its power, so the per-bin standard error is at
  // most 0.5 / sqrt(rays) = 0.0056 at 8000 rays. The pearl reflects 0.29 (770 nm) to 0.42
  // (510 nm): both ends are more than 0.03, > 5 sigma, inside [0.25, 0.45].
  double lo = 1, hi = 0;
  for (size_t b = 0; b < bins.size(); ++b) {
    std::printf("  %5.1f nm  R %.4f\n", bins[b].center_nm, (*r)[b]);
    lo = std::min(lo, (*r)[b]);
    hi = std::max(hi, (*r)[b]);
    EXPECT_GE((*r)[b], 0.25) << bins[b].center_nm << " nm";
    EXPECT_LE((*r)[b], 0.45) << bins[b].center_nm << " nm";
  }
  std::printf("pearl: reflectance min %.4f max %.4f\n", lo, hi);
}

}  // namespace
}  // namespace gonio::paints
