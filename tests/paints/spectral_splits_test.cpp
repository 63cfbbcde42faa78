// Physics: the spectrally aware tree of issue 31 (plan.spectral_splits, the default since: a
// Fresnel event whose transmitted child would enter an absorbing sphere or layer that parts the
// ray's bins traces both children, once per incident ray; worker/ray_tree.h kSpectralSplits) is
// the split tree's estimator in expectation. A deterministic split and power-proportional Russian
// roulette are each exact in expectation (section 2: "below that, choose one branch"), so where
// the tree splits may change the noise only: on every paint preset at theta 0 and 60, per bin,
// R must agree with the split tree's (`--branching split`) within 4 combined standard errors, and
// the ledger must close within 1e-6 (energy_test's bound) with |cut_off| <= 1e-3. And the splits
// must happen where a pigment absorbs, and only there: a plan without them, or one of the split
// tree, traces bit for bit as before issue 31.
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

proto::SamplingPlan SplitTree(double theta, uint64_t rays, uint64_t seed) {
  proto::SamplingPlan p = OnePlan(theta, rays, 20, seed);
  p.set_scatter_splits(8);  // client/cli/sampling_flags.cpp, --branching split
  p.set_surface_splits(false);
  p.set_platelet_splits(1);
  return p;
}

class SpectralSplits : public ::testing::TestWithParam<Case> {};

TEST_P(SpectralSplits, DefaultTreeAgreesWithTheSplitTreeAndClosesItsLedger) {
  const Case c = GetParam();
  absl::StatusOr<proto::Material> m = Preset(c.preset);
  ASSERT_TRUE(m.ok()) << m.status();
  for (double theta : {0.0, 60.0}) {
    const proto::SamplingPlan split = SplitTree(theta, c.rays, 31);
    const proto::SamplingPlan fresh = OnePlan(theta, c.rays, 20, 32);  // the default tree
    absl::StatusOr<proto::CaptureTree> a = Trace(*m, split), b = Trace(*m, fresh);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    const std::vector<double> ea = ReflectanceError(*a), eb = ReflectanceError(*b);
    const std::vector<double> residual = EnergyResidual(b->energy());
    double worst = 0, worst_residual = 0;
    for (int k = 0; k < 20; ++k) {
      const double ra = a->energy().reflected(k), rb = b->energy().reflected(k);
      const double sigma = std::hypot(ea[k], eb[k]);
      ASSERT_GT(sigma, 0.0) << c.preset << " theta " << theta << " bin " << k;
      EXPECT_LE(std::abs(ra - rb), 4 * sigma)
          << c.preset << " theta " << theta << " bin " << k << ": R " << ra << " (split) vs " << rb
          << " (default)";
      worst = std::max(worst, std::abs(ra - rb) / sigma);
      worst_residual = std::max(worst_residual, std::abs(residual[k]));
      EXPECT_LE(std::abs(residual[k]), 1e-6) << c.preset << " theta " << theta << " bin " << k;
      EXPECT_LE(std::abs(b->energy().cut_off(k)), 1e-3) << c.preset << " bin " << k;
    }
    std::printf(
        "%-18s theta %2.0f: worst |dR| %.2f sigma, ledger residual %.1e; segments per ray %.1f "
        "(split) %.1f (default)\n",
        c.preset.c_str(), theta, worst, worst_residual, double(a->segments()) / c.rays,
        double(b->segments()) / c.rays);
  }
}

// The presets with pigment spheres, platelets or flakes. Rays: about 1 s of both trees each.
INSTANTIATE_TEST_SUITE_P(
    Paints, SpectralSplits,
    ::testing::Values(Case{"paint-rough-0", 2000}, Case{"paint-rough-1.5", 2000},
                      Case{"paint-rough-3", 2000}, Case{"paint-rough-6", 2000},
                      Case{"paint-particle-10", 2000}, Case{"paint-particle-20", 2000},
                      Case{"paint-particle-40", 2000}, Case{"paint-particle-80", 2000},
                      Case{"clearcoat-paint", 2000}, Case{"pearl", 400}, Case{"pearl-3coat", 300},
                      Case{"pearl-rutile", 300}, Case{"iridescent-blue", 400},
                      Case{"metallic-silver", 400}),
    [](const ::testing::TestParamInfo<Case>& i) {
      std::string n = i.param.preset;
      std::replace(n.begin(), n.end(), '-', '_');
      std::replace(n.begin(), n.end(), '.', '_');
      return n;
    });

std::string Bytes(const proto::CaptureTree& t) {
  proto::CaptureTree s = t;
  s.clear_trace_seconds();
  return s.SerializeAsString();
}

// Where a pigment parts the bins the default tree splits (more segments per ray than without
// spectral splits); where nothing does (a clear rough interface, the pearl's platelets) it traces
// bit for bit as without them; and the split tree, which never asks for them, is the same tree
// whether or not it says so.
TEST(SpectralSplits, SplitOnlyWhereAPigmentPartsTheBins) {
  absl::StatusOr<proto::Material> paint = Preset("paint-rough-3");
  ASSERT_TRUE(paint.ok()) << paint.status();
  proto::SamplingPlan none = OnePlan(30, 1000, 20);
  none.set_spectral_splits(0);
  absl::StatusOr<proto::CaptureTree> a = Trace(*paint, OnePlan(30, 1000, 20)),
                                     b = Trace(*paint, none);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  std::printf("paint-rough-3: %.1f segments per ray with spectral splits, %.1f without\n",
              double(a->segments()) / 1000, double(b->segments()) / 1000);
  EXPECT_GT(double(a->segments()), 1.3 * double(b->segments()));
  for (const char* preset : {"rough-interface-3", "pearl"}) {
    absl::StatusOr<proto::Material> m = Preset(preset);
    ASSERT_TRUE(m.ok()) << m.status();
    proto::SamplingPlan off = OnePlan(30, 300, 20);
    off.set_spectral_splits(0);
    absl::StatusOr<proto::CaptureTree> on = Trace(*m, OnePlan(30, 300, 20)),
                                       without = Trace(*m, off);
    ASSERT_TRUE(on.ok()) << on.status();
    ASSERT_TRUE(without.ok()) << without.status();
    EXPECT_TRUE(Bytes(*on) == Bytes(*without)) << preset;
  }
  proto::SamplingPlan split = SplitTree(30, 500, 0), said = SplitTree(30, 500, 0);
  said.set_spectral_splits(0);
  absl::StatusOr<proto::CaptureTree> s = Trace(*paint, split), t = Trace(*paint, said);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_TRUE(Bytes(*s) == Bytes(*t)) << "the split tree took spectral splits";
}

}  // namespace
}  // namespace gonio::paints
