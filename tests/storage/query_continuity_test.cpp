// Issue 26 item 1: the query's point values are continuous in the outgoing direction inside a
// sphere -- across cell edges of any levels, octant roots and the horizon. Issue 26's presets
// sampled every 10 degrees (4 x 10^4 rays): at the sampled theta_i 30, along phi_o 150, 162 and
// 180 (and 120 for the smooth-top paint), adjacent 0.1-degree steps in theta_o differ by at most
// 3% wherever f exceeds 5% of the slice's peak (off the smooth top's mirror spike). The point
// values before issue 26 -- each cell's quadratic fitted and flux-scaled on its own -- stepped by
// up to 12x across an edge (storage/query_index.cpp, Assemble).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gonio/storage/query.h"
#include "traced.h"

namespace gonio::storage {
namespace {

struct Scan {
  int compared = 0, beyond = 0;
  double worst = 0, at = 0;
};

// Adjacent 0.1-degree steps of the bin-mean f(theta_o) along phi_o at incident (theta_i, 0).
Scan ScanSlice(const BrdfQuery& q, double theta_i, double phi_o, double skip_lo, double skip_hi) {
  std::vector<double> f(q.bins()), slice;
  const Vec3 in = DirectionFromAngles(theta_i, 0);
  for (int k = 0; k < 900; ++k) {
    const absl::Status s = q.Evaluate(in, DirectionFromAngles(0.05 + 0.1 * k, phi_o), f.data());
    EXPECT_TRUE(s.ok()) << s;
    double m = 0;
    for (double v : f) m += v / f.size();
    slice.push_back(m);
  }
  double peak = 0;
  for (int k = 0; k < 900; ++k) {
    const double t = 0.05 + 0.1 * k;
    if (t < skip_lo || t > skip_hi) peak = std::max(peak, slice[k]);
  }
  Scan s;
  for (int k = 1; k < 900; ++k) {
    const double t = 0.1 * k;
    if (t >= skip_lo && t <= skip_hi) continue;
    if (slice[k - 1] < 0.05 * peak || slice[k] < 0.05 * peak) continue;
    const double step = std::abs(slice[k] / slice[k - 1] - 1);
    ++s.compared;
    if (step > 0.03) ++s.beyond;
    if (step > s.worst) s.worst = step, s.at = t;
  }
  return s;
}

TEST(QueryContinuity, AdjacentStepsInThetaOAtASampledThetaI) {
  std::vector<double> thetas;
  for (int t = 0; t <= 80; t += 10) thetas.push_back(t);
  for (const char* name : {"rough-interface-3", "paint-rough-3", "paint-particle-10"}) {
    const BrdfDatabase db =
        testing::TraceJob(testing::Preset(name), testing::MakePlan(thetas, 40000, 20));
    absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(db.sphere);
    ASSERT_TRUE(q.ok()) << q.status();
    const bool smooth_top = std::string(name) == "paint-particle-10";
    std::vector<double> phis = {150, 162, 180};
    if (smooth_top) phis.push_back(120);
    for (double phi : phis) {
      // The smooth top's mirror reflection is a spike in the cells around theta_o 30 on phi 180.
      const bool spike = smooth_top && phi == 180;
      const Scan s = ScanSlice(**q, 30, phi, spike ? 26 : -1, spike ? 34 : -1);
      std::printf(
          "%s, theta_i 30, phi_o %3.0f: %d steps above 5%% of the peak, worst %.4f at "
          "theta_o %.1f, %d beyond 3%%\n",
          name, phi, s.compared, s.worst, s.at, s.beyond);
      EXPECT_GT(s.compared, 100) << name << " phi " << phi;
      EXPECT_LE(s.worst, 0.03) << name << " phi " << phi << " at theta_o " << s.at;
    }
  }
}

}  // namespace
}  // namespace gonio::storage
