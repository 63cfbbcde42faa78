// Issue 26 item 3: between incident samples the albedo is the integral of what Evaluate returns,
// and both stay close to the truth. Issue 26's presets sampled every 10 degrees from 0 to 80
// (4 x 10^4 rays, 20 bins): at theta_i 65 and 75 the hemisphere integral of f cos theta_o
// (this test's own quadrature) is within 1% of BrdfQuery::AlbedoAt (`gonio albedo`; 0.01%
// seen) and within 3% of a direct trace at that angle (0.33-0.69% seen). Before issue 26 the
// integral was 6.5% below the direct trace at 75 and 11% below AlbedoAt (5.8% at 65), which
// mixed the samples' sums linearly; with the log mix alone it stood 7.1% (rough-interface-3)
// and 3.7% (paint-rough-3) below the direct trace at 75, and the samples' chord 4.1% and 2.7%
// above: the query now scales the mix to the albedos' monotone cubic in theta.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gonio/storage/query.h"
#include "monotone_cubic.h"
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
      EXPECT_NEAR(eval / truth, 1.0, 0.03) << name << " " << theta;
    }
  }
}

// A mirror-like material between samples: gold-film (50 nm of gold on glass, both faces smooth)
// reflects and transmits through spike cells, deltas the query mixes linearly and takes to the
// query's cos theta_o, then scales to the albedo interpolated in theta (storage/query.cpp,
// Evaluate). Sampled every 10 degrees to 80 and at 89, AlbedoAt between samples against a
// direct trace at that angle: R within 1% (0.41% seen), T within 6% (4.6% seen at 87, where T
// falls 0.028 -> 0.005 between the samples); and against this test's own monotone cubic
// (Fritsch-Carlson) through the samples' albedos, per bin within 1e-9 relative (1e-13 seen).
// Before, R stood 1.9% and 5.0% high at 65 and 75, 36% low at 82.5 and 50% high at 87: the spikes
// were mixed geometrically at the sample's cos theta, and near a sample's horizon its own mirror
// spike was read at the query's direction a second time; their chord alone stands 1.8% high at 85.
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
  // The sampled albedos per bin, R and T: [theta][bin].
  std::vector<std::vector<double>> sr, st;
  for (double t : thetas) {
    absl::StatusOr<Albedo> s = (*q)->AlbedoAt(DirectionFromAngles(t, 0));
    ASSERT_TRUE(s.ok());
    sr.push_back(s->reflectance);
    st.push_back(s->transmittance);
  }
  auto cubic = [&](const std::vector<std::vector<double>>& y, size_t b, double x) {
    std::vector<double> col;
    for (const std::vector<double>& row : y) col.push_back(row[b]);
    return testing::MonotoneCubic(thetas, col, x);
  };
  for (double theta : at) {
    absl::StatusOr<Albedo> a = (*q)->AlbedoAt(DirectionFromAngles(theta, 0));
    absl::StatusOr<Albedo> da = (*d)->AlbedoAt(DirectionFromAngles(theta, 0));
    ASSERT_TRUE(a.ok() && da.ok());
    const double r = Mean(a->reflectance), truth = Mean(da->reflectance);
    const double tr = Mean(a->transmittance), truth_t = Mean(da->transmittance);
    double worst = 0;  // relative, per bin, against the cubic through the samples
    for (size_t b = 0; b < a->reflectance.size(); ++b) {
      worst = std::max({worst, std::abs(a->reflectance[b] / cubic(sr, b, theta) - 1),
                        std::abs(a->transmittance[b] / cubic(st, b, theta) - 1)});
    }
    std::printf(
        "gold-film at theta_i %4.1f: AlbedoAt R %.5f, direct %.5f (%+.2f%%); T %.5f, direct %.5f "
        "(%+.2f%%); per bin against the cubic through the samples, worst %.1e\n",
        theta, r, truth, 100 * (r / truth - 1), tr, truth_t, 100 * (tr / truth_t - 1), worst);
    EXPECT_NEAR(r / truth, 1.0, 0.01) << theta;
    EXPECT_NEAR(tr / truth_t, 1.0, 0.06) << theta;
    EXPECT_LT(worst, 1e-9) << theta;
  }
}

}  // namespace
}  // namespace gonio::storage
