// Physics: the ray tree of issue 9's time to accuracy (plan.scatter_splits 0,
// plan.surface_splits, plan.platelet_splits 0; the default since) is the same estimator in
// expectation as the one before it (8 splits, 1 at platelets, no surface splits). Deterministic
// splits and power-proportional Russian roulette are each exact in expectation (section 2: "below
// that, choose one branch"), so fewer splits may only change the noise: per bin, R must agree with
// the default tree's within 4 combined standard errors, the ledger must balance as energy_test
// asks, and the point of it -- fewer segments per ray -- must hold.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "paint_util.h"

namespace gonio::paints {
namespace {

struct Case {
  std::string preset;
  uint64_t rays;
};

class ScatterSplits : public ::testing::TestWithParam<Case> {};

TEST_P(ScatterSplits, FewerSplitsKeepReflectanceAndEnergyAndCostLess) {
  const Case c = GetParam();
  absl::StatusOr<proto::Material> m = Preset(c.preset);
  ASSERT_TRUE(m.ok()) << m.status();
  for (double theta : {0.0, 60.0}) {
    proto::SamplingPlan today = OnePlan(theta, c.rays, 20, 11);
    today.set_scatter_splits(8);  // the tree before issue 9 (`--branching split`)
    today.set_surface_splits(false);
    today.set_platelet_splits(1);
    proto::SamplingPlan fresh = OnePlan(theta, c.rays, 20, 12);
    fresh.set_scatter_splits(0);
    fresh.set_surface_splits(true);
    fresh.set_platelet_splits(0);
    absl::StatusOr<proto::CaptureTree> a = Trace(*m, today), b = Trace(*m, fresh);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    const std::vector<double> ea = ReflectanceError(*a), eb = ReflectanceError(*b);
    const std::vector<double> residual = EnergyResidual(b->energy());
    double worst = 0;
    for (int k = 0; k < 20; ++k) {
      const double ra = a->energy().reflected(k), rb = b->energy().reflected(k);
      const double sigma = std::hypot(ea[k], eb[k]);
      ASSERT_GT(sigma, 0.0) << c.preset << " theta " << theta << " bin " << k;
      EXPECT_LE(std::abs(ra - rb), 4 * sigma)
          << c.preset << " theta " << theta << " bin " << k << ": R " << ra << " (8 splits) vs "
          << rb << " (0 + surface, platelet 0)";
      worst = std::max(worst, std::abs(ra - rb) / sigma);
      EXPECT_LE(std::abs(residual[k]), 1e-6) << c.preset << " theta " << theta << " bin " << k;
      EXPECT_LE(std::abs(b->energy().cut_off(k)), 1e-3) << c.preset << " bin " << k;
    }
    const double ratio = double(b->segments()) / double(a->segments());
    std::printf("%s theta %g: worst |dR| %.2f sigma; segments per ray %.1f (8 splits) -> %.1f\n",
                c.preset.c_str(), theta, worst, double(a->segments()) / c.rays,
                double(b->segments()) / c.rays);
    EXPECT_LT(ratio, 0.6) << c.preset << " theta " << theta;
  }
}

INSTANTIATE_TEST_SUITE_P(Paints, ScatterSplits,
                         ::testing::Values(Case{"paint-rough-3", 4000}, Case{"pearl", 300}),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.preset;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

}  // namespace
}  // namespace gonio::paints
