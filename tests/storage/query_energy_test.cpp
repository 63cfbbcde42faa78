// Issue 26 item 3: between incident samples the albedo is the integral of what Evaluate returns,
// and both stay close to the truth. Issue 26's presets sampled every 10 degrees from 0 to 80
// (4 x 10^4 rays, 20 bins): at theta_i 65 and 75 the hemisphere integral of f cos theta_o
// (this test's own quadrature) is within 1% of BrdfQuery::AlbedoAt (`gonio albedo`), and at 65
// within 3% of a direct trace at that angle. Before issue 26 the integral was 6.5% below the
// direct trace at 75 and 11% below AlbedoAt (5.8% at 65), which mixed the samples' sums
// linearly. Not met yet: at 75 the integral is 6.7% (rough-interface-3) and 4.3%
// (paint-rough-3) below the direct trace.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gonio/storage/query.h"
#include "traced.h"

namespace gonio::storage {
namespace {

// The wavelength-mean hemisphere integral of f |cos theta_o| at incident (theta_i, 0): midpoint
// rule on 0.1 degree in theta_o and 1 degree in phi_o, upper (reflection) or lower hemisphere.
double Integral(const BrdfQuery& q, double theta_i, bool transmitted) {
  std::vector<double> f(q.bins());
  const Vec3 in = DirectionFromAngles(theta_i, 0);
  double sum = 0;
  const double dt = 0.1 * kPi / 180, dp = kPi / 180;
  for (int i = 0; i < 900; ++i) {
    const double t = (i + 0.5) * dt;
    for (int j = 0; j < 360; ++j) {
      const double p = (j + 0.5) * dp;
      Vec3 out(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
      if (transmitted) out.z = -out.z;
      EXPECT_TRUE(q.Evaluate(in, out, f.data()).ok());
      double m = 0;
      for (double v : f) m += v / f.size();
      sum += m * std::cos(t) * std::sin(t) * dt * dp;
    }
  }
  return sum;
}

double Mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / v.size();
  return m;
}

TEST(QueryEnergy, AlbedoBetweenSamplesIsTheIntegralOfEvalAndNearADirectTrace) {
  std::vector<double> thetas;
  for (int t = 0; t <= 80; t += 10) thetas.push_back(t);
  for (const char* name : {"rough-interface-3", "paint-rough-3"}) {
    const proto::Material m = testing::Preset(name);
    const BrdfDatabase db = testing::TraceJob(m, testing::MakePlan(thetas, 40000, 20));
    absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(db.sphere);
    ASSERT_TRUE(q.ok()) << q.status();
    for (double theta : {65.0, 75.0}) {
      const double eval = Integral(**q, theta, false);
      absl::StatusOr<Albedo> a = (*q)->AlbedoAt(DirectionFromAngles(theta, 0));
      ASSERT_TRUE(a.ok()) << a.status();
      const double albedo = Mean(a->reflectance);
      // A direct trace at theta: its records' ratios sum to its albedo.
      const BrdfDatabase direct = testing::TraceJob(m, testing::MakePlan({theta}, 40000, 20));
      absl::StatusOr<std::shared_ptr<const BrdfQuery>> d = BrdfQuery::Create(direct.sphere);
      ASSERT_TRUE(d.ok()) << d.status();
      absl::StatusOr<Albedo> da = (*d)->AlbedoAt(DirectionFromAngles(theta, 0));
      ASSERT_TRUE(da.ok()) << da.status();
      const double truth = Mean(da->reflectance);
      std::printf(
          "%s at theta_i %.0f: integral of eval %.5f, AlbedoAt %.5f (%+.2f%%), direct "
          "trace %.5f (%+.2f%%)\n",
          name, theta, eval, albedo, 100 * (eval / albedo - 1), truth, 100 * (eval / truth - 1));
      EXPECT_NEAR(eval / albedo, 1.0, 0.01) << name << " " << theta;
      if (theta == 65) {
        EXPECT_NEAR(eval / truth, 1.0, 0.03) << name << " " << theta;
      }
    }
  }
}

// A mirror-like material between samples: gold-film (50 nm of gold on glass, both faces smooth)
// reflects and transmits through spike cells, deltas the query mixes linearly and takes to the
// query's cos theta_o (storage/query.cpp, Evaluate). Sampled every 10 degrees to 80 and at 89,
// AlbedoAt between samples is the chord of the bracketing samples' albedos, linear in theta
// (within 1e-4: what the eval of a delta integrates to), R and T; and within 3% of a direct
// trace at that angle (the chord's own error, R(theta) being convex: 0.4% at 65, 2.2% at 85).
// Before, R stood 1.9% and 5.0% high at 65 and 75, 36% low at 82.5 and 50% high at 87: the
// spikes were mixed geometrically at the sample's cos theta, and near a sample's horizon its own
// mirror spike was read at the query's direction a second time.
TEST(QueryEnergy, AMirrorLikeFilmKeepsItsReflectanceBetweenSamples) {
  const proto::Material m = testing::Preset("gold-film");
  std::vector<double> thetas;
  for (int t = 0; t <= 80; t += 10) thetas.push_back(t);
  thetas.push_back(89);
  const BrdfDatabase db = testing::TraceJob(m, testing::MakePlan(thetas, 2000, 20));
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(db.sphere);
  ASSERT_TRUE(q.ok()) << q.status();
  const std::vector<double> at = {65, 75, 82.5, 85, 87};
  const BrdfDatabase direct = testing::TraceJob(m, testing::MakePlan(at, 2000, 20));
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> d = BrdfQuery::Create(direct.sphere);
  ASSERT_TRUE(d.ok()) << d.status();
  for (double theta : at) {
    absl::StatusOr<Albedo> a = (*q)->AlbedoAt(DirectionFromAngles(theta, 0));
    absl::StatusOr<Albedo> da = (*d)->AlbedoAt(DirectionFromAngles(theta, 0));
    ASSERT_TRUE(a.ok() && da.ok());
    const double r = Mean(a->reflectance), truth = Mean(da->reflectance);
    const double tr = Mean(a->transmittance);
    // The chord: the bracketing samples' albedos, linear in theta.
    const double lo = theta < 80 ? std::floor(theta / 10) * 10 : 80, hi = theta < 80 ? lo + 10 : 89;
    absl::StatusOr<Albedo> alo = (*q)->AlbedoAt(DirectionFromAngles(lo, 0));
    absl::StatusOr<Albedo> ahi = (*q)->AlbedoAt(DirectionFromAngles(hi, 0));
    ASSERT_TRUE(alo.ok() && ahi.ok());
    const double u = (theta - lo) / (hi - lo);
    const double chord = (1 - u) * Mean(alo->reflectance) + u * Mean(ahi->reflectance);
    const double chord_t = (1 - u) * Mean(alo->transmittance) + u * Mean(ahi->transmittance);
    std::printf(
        "gold-film at theta_i %4.1f: AlbedoAt R %.5f, chord %.5f (%+.1e), direct %.5f (%+.2f%%); "
        "T %.5f, chord %.5f (%+.1e)\n",
        theta, r, chord, r / chord - 1, truth, 100 * (r / truth - 1), tr, chord_t,
        tr / chord_t - 1);
    EXPECT_NEAR(r / chord, 1.0, 1e-4) << theta;
    EXPECT_NEAR(tr / chord_t, 1.0, 1e-4) << theta;
    EXPECT_NEAR(r / truth, 1.0, 0.03) << theta;
  }
}

}  // namespace
}  // namespace gonio::storage
