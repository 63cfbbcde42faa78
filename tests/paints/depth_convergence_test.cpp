// Physics: nothing bright is cut by the depth bound, on every paint preset at theta 0 and 60
// (issue 9 item 2). A scattered ray used to end only by absorption or at max_depth 64, so light
// trapped by total internal reflection in weakly absorbing bands was cut while still bright (16%
// of R at 630-750 nm in paint-particle-10 at theta 0). Scattered rays now end by roulette below
// 1e-4 of the incident power (worker/ray_tree.h, kScatterRoulette), so for every paint:
//  - cut_off is at most 1e-3 of the incident power in every bin, at the plan's depth bound and
//    at four times it, and
//  - R converges: raising plan.max_depth four-fold changes it by less than its Monte Carlo error
//    in every bin (the same rays, so what differs is only what the bound cut).
// tests/paints/depth_test.cpp checks the three presets issue 9 measured at theta 0 with more rays.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "paint_util.h"

namespace gonio::paints {
namespace {

class DepthConvergence : public ::testing::TestWithParam<std::string> {};

TEST_P(DepthConvergence, CutOffWithinOnePerMilleAndRIndependentOfTheDepthBound) {
  const std::string name = GetParam();
  absl::StatusOr<proto::Material> m = Preset(name);
  ASSERT_TRUE(m.ok()) << m.status();
  // Platelet paints cost a few ms per ray (issue 9 item 5): fewer rays, so the test stays within
  // seconds; the criterion scales with their error.
  const bool platelets = name == "pearl" || name == "iridescent-blue";
  const uint64_t rays = platelets ? 300 : 1000;
  for (double theta : {0.0, 60.0}) {
    const double start = Now();
    const proto::SamplingPlan base = OnePlan(theta, rays, 20);
    proto::SamplingPlan deep = base;
    deep.set_max_depth(base.max_depth() * 4);
    absl::StatusOr<proto::CaptureTree> a = Trace(*m, base), b = Trace(*m, deep);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    const std::vector<double> err = ReflectanceError(*a);
    double worst = 0.0, worst_cut = 0.0;
    int at = 0, cut_at = 0;
    for (int k = 0; k < 20; ++k) {
      const double d = std::abs(a->energy().reflected(k) - b->energy().reflected(k));
      EXPECT_GT(err[k], 0.0) << name << " theta " << theta << " bin " << k;
      EXPECT_LE(d, err[k]) << name << " theta " << theta << " bin " << k << ": R "
                           << a->energy().reflected(k) << " at max_depth " << base.max_depth()
                           << ", " << b->energy().reflected(k) << " at " << deep.max_depth();
      for (const proto::CaptureTree* t : {&*a, &*b}) {
        const double cut = std::abs(t->energy().cut_off(k));
        EXPECT_LE(cut, 1e-3) << name << " theta " << theta << " bin " << k << " at max_depth "
                             << (t == &*a ? base.max_depth() : deep.max_depth());
        if (cut > worst_cut) {
          worst_cut = cut;
          cut_at = k;
        }
      }
      if (err[k] > 0 && d / err[k] > worst) {
        worst = d / err[k];
        at = k;
      }
    }
    std::printf(
        "%s theta %2.0f (%llu rays, %.1f s): max |R(depth %u) - R(depth %u)| / MC error %.3f "
        "(bin %d: R %.4f, error %.4f); max |cut| %.2e (bin %d)\n",
        name.c_str(), theta, static_cast<unsigned long long>(rays), SecondsSince(start),
        base.max_depth(), deep.max_depth(), worst, at, a->energy().reflected(at), err[at],
        worst_cut, cut_at);
  }
}

std::string Name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  std::replace(s.begin(), s.end(), '-', '_');
  std::replace(s.begin(), s.end(), '.', '_');
  return s;
}

// Every paint preset: the paint-rough and paint-particle series and the two platelet paints.
INSTANTIATE_TEST_SUITE_P(EveryPaint, DepthConvergence,
                         ::testing::Values("paint-rough-0", "paint-rough-1.5", "paint-rough-3",
                                           "paint-rough-6", "paint-particle-10",
                                           "paint-particle-20", "paint-particle-40",
                                           "paint-particle-80", "iridescent-blue", "pearl"),
                         Name);

}  // namespace
}  // namespace gonio::paints
