// Physics: nothing bright is cut by the depth bound (issue 9 item 2). Light trapped by total
// internal reflection in a weakly absorbing band used to be cut while still bright at max_depth
// 64 (16% of R at 630-750 nm in paint-particle-10, 11% and 10% at 450 nm in paint-rough-0 and -6).
// Scattered rays now end by roulette, so the reflectance must not depend on the depth bound:
// raising plan.max_depth four-fold changes R by less than its Monte Carlo error in every bin, and
// cut_off stays within 1e-3 at both bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "paint_util.h"

namespace gonio::paints {
namespace {

TEST(Depth, RaisingTheDepthBoundDoesNotChangeTheReflectance) {
  for (const std::string name : {"paint-particle-10", "paint-rough-0", "paint-rough-6"}) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << m.status();
    const proto::SamplingPlan base = OnePlan(0.0, 1500, 20);
    proto::SamplingPlan deep = base;
    deep.set_max_depth(base.max_depth() * 4);
    absl::StatusOr<proto::CaptureTree> a = Trace(*m, base), b = Trace(*m, deep);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    const std::vector<double> err = ReflectanceError(*a);
    double worst = 0.0, worst_cut = 0.0;
    int at = 0;
    for (int k = 0; k < 20; ++k) {
      const double d = std::abs(a->energy().reflected(k) - b->energy().reflected(k));
      EXPECT_GT(err[k], 0.0) << name << " bin " << k;
      EXPECT_LE(d, err[k]) << name << " bin " << k << ": R " << a->energy().reflected(k)
                           << " at max_depth " << base.max_depth() << ", "
                           << b->energy().reflected(k) << " at " << deep.max_depth();
      for (const proto::CaptureTree* t : {&*a, &*b}) {
        worst_cut = std::max(worst_cut, std::abs(t->energy().cut_off(k)));
        EXPECT_LE(std::abs(t->energy().cut_off(k)), 1e-3) << name << " bin " << k;
      }
      if (d / err[k] > worst) {
        worst = d / err[k];
        at = k;
      }
    }
    std::printf(
        "%s: max |R(depth %u) - R(depth %u)| / MC error %.3f (bin %d: R %.4f, error "
        "%.4f); max |cut| %.2e\n",
        name.c_str(), base.max_depth(), deep.max_depth(), worst, at, a->energy().reflected(at),
        err[at], worst_cut);
  }
}

}  // namespace
}  // namespace gonio::paints
