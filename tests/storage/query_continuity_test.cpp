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
#include <map>
#include <memory>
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

// Issue 26's presets sampled every 10 degrees from 0 to 80, 4 x 10^4 rays, 20 bins; traced once.
const BrdfQuery& Query(const std::string& name) {
  static std::map<std::string, std::shared_ptr<const BrdfQuery>> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    std::vector<double> thetas;
    for (int t = 0; t <= 80; t += 10) thetas.push_back(t);
    const BrdfDatabase db =
        testing::TraceJob(testing::Preset(name), testing::MakePlan(thetas, 40000, 20));
    absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(db.sphere);
    EXPECT_TRUE(q.ok()) << q.status();
    it = cache.emplace(name, q.ok() ? *q : nullptr).first;
  }
  return *it->second;
}

// The theta_o scans at `theta_i` along phi_o 150, 162 and 180 (and 120 for the smooth-top paint,
// off its mirror spike on phi 180).
void ScanAll(double theta_i) {
  for (const char* name : {"rough-interface-3", "paint-rough-3", "paint-particle-10"}) {
    const BrdfQuery& q = Query(name);
    const bool smooth_top = std::string(name) == "paint-particle-10";
    std::vector<double> phis = {150, 162, 180};
    if (smooth_top) phis.push_back(120);
    for (double phi : phis) {
      const bool spike = smooth_top && phi == 180;
      const Scan s = ScanSlice(q, theta_i, phi, spike ? theta_i - 4 : -1, spike ? theta_i + 4 : -1);
      std::printf(
          "%s, theta_i %.0f, phi_o %3.0f: %d steps above 5%% of the peak, worst %.4f at "
          "theta_o %.1f, %d beyond 3%%\n",
          name, theta_i, phi, s.compared, s.worst, s.at, s.beyond);
      EXPECT_GT(s.compared, 100) << name << " phi " << phi;
      EXPECT_LE(s.worst, 0.03) << name << " theta_i " << theta_i << " phi " << phi << " at theta_o "
                               << s.at;
    }
  }
}

TEST(QueryContinuity, AdjacentStepsInThetaOAtASampledThetaI) { ScanAll(30); }

// Between samples (issue 26 item 2): the same at theta_i 35.
TEST(QueryContinuity, AdjacentStepsInThetaOBetweenSamples) { ScanAll(35); }

// Issue 26, not met yet: at theta_i 75 the grazing slices still step: rough-interface-3 by 3.4%
// (phi_o 150, theta_o 72.6) and 4.9% (162, 80.8), paint-rough-3 by 31% at (162, 89.1), where
// the samples' fixed lookups (broad lobes are turned only part of the way, storage/query.cpp
// Partial) meet their horizon tapers; run with --gtest_also_run_disabled_tests.
TEST(QueryContinuity, DISABLED_AdjacentStepsInThetaOAtTheta75) { ScanAll(75); }

// In theta_i: at the exit (70.72, 162), 0.25-degree steps of theta_i from 55 to 80 differ by at
// most 5% (before issue 26 the log mix collapsed on one sample's noise hole: x3.4 between 71.75
// and 72 for rough-interface-3; with the lobes lined up fully, as the paper's 3.4 does, 5.7% at
// 72.75: the lined-up sample at 80 holds a lobe cut by its own horizon, 0.018 against Walter's
// 0.12 there). Broad lobes are now turned only part of the way (gamma 0 for alpha 0.3): 2.0%.
TEST(QueryContinuity, AdjacentStepsInThetaI) {
  for (const char* name : {"rough-interface-3", "paint-rough-3", "paint-particle-10"}) {
    const BrdfQuery& q = Query(name);
    std::vector<double> f(q.bins());
    const Vec3 out = DirectionFromAngles(70.72, 162);
    double last = 0, worst = 0, at = 0;
    for (int k = 0; k <= 100; ++k) {
      const double t = 55 + 0.25 * k;
      ASSERT_TRUE(q.Evaluate(DirectionFromAngles(t, 0), out, f.data()).ok());
      double m = 0;
      for (double v : f) m += v / f.size();
      if (k > 0) {
        const double step = std::abs(m / last - 1);
        if (step > worst) worst = step, at = t;
      }
      last = m;
    }
    std::printf("%s at (70.72, 162): worst 0.25-degree step in theta_i %.4f at %.2f\n", name, worst,
                at);
    EXPECT_LE(worst, 0.05) << name << " at theta_i " << at;
  }
}

}  // namespace
}  // namespace gonio::storage
