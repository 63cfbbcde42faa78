// Polarimetric records of a paint (issue 32, "Depolarization"): paint-rough-1.5 near the Brewster
// angle of its matrix (n 1.3: 52.4 degrees). Its rough top's specular lobe is the surface's
// Fresnel reflection, strongly s-polarized there (R_p ~ 0); its body reflection has crossed the
// top twice and been scattered by many spheres along paths of unrelated Jones matrices, whose
// incoherent sum depolarizes. Every stored matrix is realizable.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../worker/mueller_test.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

using storage::Mueller;

TEST(PolarimetricPaintTest, RoughTopLobeIsPolarizedNearBrewsterBodyIsDepolarized) {
  absl::StatusOr<proto::Material> m = Preset("paint-rough-1.5");
  ASSERT_TRUE(m.ok()) << m.status();
  const double theta = 52.0;
  proto::SamplingPlan plan = OnePlan(theta, 20000, 8);
  plan.set_polarimetric(true);
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
  ASSERT_TRUE(t.ok()) << t.status();
  std::printf("traced %llu rays in %.1f s\n", (unsigned long long)plan.rays(), SecondsSince(start));
  const int bins = t->wavelength_nm_size();
  // Records summed over two regions (incoherent sums add Mueller matrices): the lobe, within 6
  // degrees of the mirror direction (the capture frame's +z: Tr), and the body, reflected more
  // than 35 degrees from it.
  Mueller lobe{}, body{};
  double lobe_var00 = 0;
  int lobe_cells = 0, body_cells = 0;
  for (const proto::CellRecord& r : t->records()) {
    if (r.transmitted()) continue;
    const Vec3 c = storage::CellCenter(r.key());
    const double from_mirror = Degrees(std::acos(std::clamp(c.z, -1.0, 1.0)));
    Mueller* sum = from_mirror < 6 ? &lobe : from_mirror > 35 ? &body : nullptr;
    if (sum == nullptr) continue;
    (from_mirror < 6 ? lobe_cells : body_cells)++;
    for (int b = 0; b < bins; ++b) {
      for (int k = 0; k < 16; ++k) (*sum)[k] += r.mueller(16 * b + k);
      if (from_mirror < 6) lobe_var00 += r.variance(b);
    }
  }
  ASSERT_GT(lobe[0], 0);
  ASSERT_GT(body[0], 0);
  const double lobe_dolp = testing::Dolp(lobe), body_dolp = testing::Dolp(body);
  const double lobe_di = testing::DepolarizationIndex(lobe),
               body_di = testing::DepolarizationIndex(body);
  std::printf(
      "theta_i %.0f: lobe (%d cells) DoLP %.3f, depolarization index %.3f, m10 %.3f; body (%d "
      "cells) DoLP %.3f, depolarization index %.3f\n",
      theta, lobe_cells, lobe_dolp, lobe_di, lobe[4] / lobe[0], body_cells, body_dolp, body_di);
  EXPECT_GE(lobe_dolp, 0.5);
  // s-polarized: S1 > 0 for natural light (x = s, storage/mueller.h).
  EXPECT_GT(lobe[4] / lobe[0], 0.5);
  // The body: what leaves for natural light is nearly unpolarized, and the matrix is close to an
  // ideal depolarizer (index 0) rather than to a Jones matrix (1).
  EXPECT_LE(body_dolp, 0.1);
  EXPECT_LE(body_di, 0.2);
  EXPECT_GT(lobe_di, 2 * body_di);
  // Every stored matrix realizable within 3 standard errors.
  int checked = 0;
  for (const proto::CellRecord& r : t->records()) {
    for (int b = 0; b < bins; ++b) {
      Mueller mm;
      double var = 0;
      for (int k = 0; k < 16; ++k) {
        mm[k] = r.mueller(16 * b + k);
        var += r.mueller_variance(16 * b + k);
      }
      const double noise = 3 * std::sqrt(var) + 1e-12 * mm[0];
      EXPECT_LE(testing::RowBoundExcess(mm), noise) << r.key() << " bin " << b;
      EXPECT_GE(testing::CloudeMinEigenvalue(mm), -noise) << r.key() << " bin " << b;
      ++checked;
    }
  }
  std::printf("%d stored matrices realizable\n", checked);
}

}  // namespace
}  // namespace gonio::paints
