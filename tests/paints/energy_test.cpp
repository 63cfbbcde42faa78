// Physics: energy conservation for every shipped preset. The tracer accounts for every unit of
// incident power as reflected, transmitted, absorbed, cut off (Russian roulette, depth) or lost
// (DISCARD sides); issue 4 asks that they add up to the incident power within 1e-6 in every bin.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "gonio/client/presets.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

class EnergyBalance : public ::testing::TestWithParam<std::string> {};

TEST_P(EnergyBalance, ReflectedTransmittedAbsorbedCutOffAddUpToTheIncidentPower) {
  absl::StatusOr<proto::Material> m = Preset(GetParam());
  ASSERT_TRUE(m.ok()) << m.status();
  for (double theta : {0.0, 60.0}) {
    const proto::SamplingPlan plan = OnePlan(theta, 200, 20);
    const double start = Now();
    absl::StatusOr<proto::CaptureTree> tree = Trace(*m, plan);
    ASSERT_TRUE(tree.ok()) << tree.status();
    const proto::EnergyBalance& e = tree->energy();
    ASSERT_EQ(e.reflected_size(), 20);
    double worst = 0;
    for (double r : EnergyResidual(e)) worst = std::max(worst, std::abs(r));
    // Issue 9 item 2 / issue 10 item 1: nothing bright is cut -- neither by the depth bound (the
    // scattered rays' termination roulette), nor by a platelet's truncated tree -- so |cut_off|
    // stays within 1e-3 of the incident power in every bin. (A sum that balances by construction
    // is then no longer the whole test: the cut is bounded on its own.)
    double worst_cut = 0;
    int worst_bin = 0;
    for (int b = 0; b < e.cut_off_size(); ++b) {
      if (std::abs(e.cut_off(b)) > worst_cut) {
        worst_cut = std::abs(e.cut_off(b));
        worst_bin = b;
      }
      EXPECT_LE(std::abs(e.cut_off(b)), 1e-3)
          << GetParam() << " at theta " << theta << " bin " << b;
    }
    std::printf(
        "%s theta %2.0f: %.2f s; bin 0: R %.4f T %.4f A %.4f cut %.2e lost %.2e; "
        "max |cut| %.2e (bin %d, R there %.4f); max |sum - 1| %.2e\n",
        GetParam().c_str(), theta, SecondsSince(start), e.reflected(0), e.transmitted(0),
        e.absorbed(0), e.cut_off(0), e.lost(0), worst_cut, worst_bin, e.reflected(worst_bin),
        worst);
    EXPECT_LE(worst, 1e-6) << GetParam() << " at theta " << theta;
    // And the captured records hold exactly the reflected and transmitted power.
    absl::StatusOr<std::vector<double>> r = Reflectance(*m, plan, *tree);
    ASSERT_TRUE(r.ok()) << r.status();
    for (int b = 0; b < 20; ++b) EXPECT_NEAR((*r)[b], e.reflected(b), 1e-9) << "bin " << b;
  }
}

std::string Name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  std::replace(s.begin(), s.end(), '-', '_');
  std::replace(s.begin(), s.end(), '.', '_');
  return s;
}

INSTANTIATE_TEST_SUITE_P(EveryPreset, EnergyBalance, ::testing::ValuesIn(client::ListPresets()),
                         Name);

}  // namespace
}  // namespace gonio::paints
