// storage::BrdfQuery, the renderer's interface to a database: it must agree with the sphere's own
// evaluation (EvaluateBrdf, IncidentBrdf) bit for bit, refuse directions outside the sampled
// range, and its Sample must return what Evaluate and Pdf say at the sampled direction.
#include "gonio/storage/query.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "traced.h"

namespace gonio::storage {
namespace {

const proto::BrdfSphere& Sphere() {
  static const proto::BrdfSphere sphere = [] {
    const proto::Material m = testing::ClearOverLambertian(1.5, 1.0, 0.6);
    proto::SamplingPlan plan = testing::MakePlan({0, 30, 60}, 20000, 4);
    plan.set_power_threshold(1e-3);
    return testing::TraceJob(m, plan).sphere;
  }();
  return sphere;
}

TEST(BrdfQuery, AnglesOfInvertsDirectionFromAngles) {
  for (double t : {0.0, 10.0, 45.0, 89.0, 120.0}) {
    for (double p : {0.0, 30.0, 200.0, 359.0}) {
      const proto::Direction a = AnglesOf(DirectionFromAngles(t, p));
      EXPECT_NEAR(a.theta_deg(), t, 1e-9);
      if (t > 0) {
        EXPECT_NEAR(a.phi_deg(), p, 1e-9) << t;
      }
    }
  }
}

TEST(BrdfQuery, AgreesWithTheSphereEverywhere) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(Sphere());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ((*q)->bins(), 4);
  EXPECT_EQ((*q)->min_theta_deg(), 0);
  EXPECT_EQ((*q)->max_theta_deg(), 60);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> f(4);
  for (int i = 0; i < 50; ++i) {
    const double ti = 60 * u(rng), pi = 360 * u(rng);
    const double to = 180 * u(rng), po = 360 * u(rng);
    const Vec3 in = DirectionFromAngles(ti, pi), out = DirectionFromAngles(to, po);
    ASSERT_TRUE((*q)->Evaluate(in, out, f.data()).ok());
    proto::Direction din = AnglesOf(in);
    absl::StatusOr<std::vector<double>> want = EvaluateBrdf(Sphere(), din, out);
    ASSERT_TRUE(want.ok()) << want.status();
    for (int b = 0; b < 4; ++b) EXPECT_EQ(f[b], (*want)[b]) << ti << " " << to;
  }
}

TEST(BrdfQuery, SampleReturnsItsOwnValueAndPdf) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(Sphere());
  ASSERT_TRUE(q.ok()) << q.status();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> f(4);
  const Vec3 in = DirectionFromAngles(42, 17);
  int drawn = 0;
  for (int i = 0; i < 200; ++i) {
    absl::StatusOr<BrdfSample> s = (*q)->Sample(in, u(rng), u(rng), u(rng));
    if (!s.ok()) continue;
    ++drawn;
    ASSERT_TRUE((*q)->Evaluate(in, s->direction, f.data()).ok());
    for (int b = 0; b < 4; ++b) EXPECT_NEAR(s->value[b], f[b], 1e-12 * (1 + f[b]));
    absl::StatusOr<double> pdf = (*q)->Pdf(in, s->direction);
    ASSERT_TRUE(pdf.ok());
    EXPECT_NEAR(s->pdf, *pdf, 1e-9 * *pdf);
    EXPECT_GT(s->pdf, 0);
  }
  EXPECT_GT(drawn, 190);
}

TEST(BrdfQuery, RefusesDirectionsOutsideTheSampledRange) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(Sphere());
  ASSERT_TRUE(q.ok()) << q.status();
  std::vector<double> f(4, -1);
  const Vec3 in = DirectionFromAngles(75, 0);
  absl::Status s = (*q)->Evaluate(in, DirectionFromAngles(30, 180), f.data());
  EXPECT_EQ(s.code(), absl::StatusCode::kOutOfRange) << s;
  EXPECT_EQ(f[0], -1);  // untouched
  EXPECT_EQ((*q)->CheckIncident(in).code(), absl::StatusCode::kOutOfRange);
  EXPECT_TRUE((*q)->CheckIncident(DirectionFromAngles(59, 0)).ok());
  EXPECT_EQ((*q)->Sample(in, 0.5, 0.5, 0.5).status().code(), absl::StatusCode::kOutOfRange);
  // Clamping puts it on the range's edge, phi kept.
  const proto::Direction c = AnglesOf((*q)->ClampIncident(in));
  EXPECT_NEAR(c.theta_deg(), 60, 1e-9);
  EXPECT_NEAR(c.phi_deg(), 0, 1e-9);
  EXPECT_TRUE((*q)->CheckIncident((*q)->ClampIncident(in)).ok());
}

// At a sampled direction AlbedoAt is the sample's sums, ComputeAlbedo's; between samples it is
// the integral of Evaluate (tests/storage/query_energy_test.cpp), which InterpolatedAlbedo
// (`gonio albedo`) returns, near the linear mix of the sums (for this clear coat over a
// Lambertian at 45, between 30 and 60: 0.4187 against 0.4107).
TEST(BrdfQuery, AlbedoMatchesComputeAlbedo) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(Sphere());
  ASSERT_TRUE(q.ok()) << q.status();
  absl::StatusOr<Albedo> a = (*q)->AlbedoAt(DirectionFromAngles(30, 0));
  absl::StatusOr<Albedo> b = ComputeAlbedo(Sphere(), 30, 0);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->reflectance, b->reflectance);
  EXPECT_GT(a->reflectance[0], 0.3);
  absl::StatusOr<Albedo> between = (*q)->AlbedoAt(DirectionFromAngles(45, 0));
  absl::StatusOr<Albedo> linear = ComputeAlbedo(Sphere(), 45, 0);
  absl::StatusOr<Albedo> cli = InterpolatedAlbedo(Sphere(), 45, 0);
  ASSERT_TRUE(between.ok() && linear.ok() && cli.ok());
  EXPECT_EQ(between->reflectance, cli->reflectance);
  EXPECT_NEAR(between->reflectance[0] / linear->reflectance[0], 1.0, 0.03);
}

TEST(BrdfQuery, EmptySphereIsRefused) {
  EXPECT_EQ(BrdfQuery::Create(proto::BrdfSphere()).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace gonio::storage
