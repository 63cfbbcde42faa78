// The Mueller BRDF through storage::BrdfQuery (issue 32 item 2): a smooth black dielectric (n
// 1.5) sampled at pairs of incident angles 2.5 degrees apart and queried half way, at the mirror
// direction, against Fresnel's closed form at the query's own angle (the normalised matrix is
// mixed linearly between the samples, so its error is second order in their spacing: 0.1-0.5%
// here, 1-2% at 5 degrees); element 00 is Evaluate's value; frames rotate as Stokes frames do;
// and interpolated matrices are realizable: a positive combination of the stored ones, so their
// Cloude margin (smallest coherency eigenvalue over M00) is never below the worst stored one's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/mueller.h"
#include "gonio/storage/query.h"
#include "gonio/worker/tracer.h"
#include "mueller_test.h"

namespace gonio::worker {
namespace {

using storage::Mueller;

absl::StatusOr<proto::BrdfSphere> Sphere(const proto::Material& m, const std::vector<double>& th,
                                         uint64_t rays, uint32_t bins = 4) {
  proto::SamplingPlan p;
  for (double t : th) p.add_theta_deg(t);
  p.set_rays(rays);
  p.set_wavelengths(bins);
  p.set_polarimetric(true);
  const proto::SamplingPlan plan = proto::WithDefaults(p);
  std::vector<proto::CaptureTree> trees;
  for (size_t i = 0; i < th.size(); ++i) {
    proto::Direction in;
    in.set_theta_deg(th[i]);
    absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, uint32_t(i), in);
    if (!t.ok()) return t.status();
    trees.push_back(*std::move(t));
  }
  return storage::MergeCaptureTrees(m, plan, std::move(trees));
}

proto::Material BlackDielectric(double n) {
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(n);
  return m;
}

proto::Direction Dir(double theta, double phi) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

TEST(MuellerQueryTest, SmoothDielectricBetweenSampledAnglesIsFresnels) {
  const double n = 1.5;
  for (const auto& [a, b] : {std::pair{30.0, 32.5}, {55.0, 57.5}, {67.5, 70.0}}) {
    absl::StatusOr<proto::BrdfSphere> s = Sphere(BlackDielectric(n), {a, b}, 16);
    ASSERT_TRUE(s.ok()) << s.status();
    absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q = storage::BrdfQuery::Create(*s);
    ASSERT_TRUE(q.ok()) << q.status();
    ASSERT_TRUE((*q)->polarimetric());
    const int bins = (*q)->bins();
    for (double theta : {a, 0.5 * (a + b), b}) {
      const Vec3 mirror = DirectionFromAngles(theta, 180);
      std::vector<double> m(16 * static_cast<size_t>(bins)), f(static_cast<size_t>(bins));
      ASSERT_TRUE((*q)->EvaluateMueller(Dir(theta, 0), mirror, m.data()).ok());
      ASSERT_TRUE((*q)->Evaluate(Dir(theta, 0), mirror, f.data()).ok());
      const double t = Radians(theta), ci = std::cos(t), st = std::sin(t) / n;
      const double ct = std::sqrt(1 - st * st);
      const double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
      const double m01 = (rs * rs - rp * rp) / (rs * rs + rp * rp);
      const double m22 = 2 * rs * rp / (rs * rs + rp * rp);
      for (int bb = 0; bb < bins; ++bb) {
        const double* mb = &m[16 * size_t(bb)];
        EXPECT_EQ(mb[0], f[size_t(bb)]);
        EXPECT_NEAR(std::abs(mb[1] / mb[0]), std::abs(m01), 1e-2) << theta;
        EXPECT_NEAR(std::hypot(mb[10], mb[11]) / mb[0], std::abs(m22), 1e-2) << theta;
        EXPECT_NEAR(mb[10] / mb[0], m22, 1e-2) << theta;
        Mueller mm;
        std::copy(mb, mb + 16, mm.begin());
        EXPECT_GE(testing::CloudeMinEigenvalue(mm), -1e-12 * mm[0]) << theta;
        EXPECT_LE(testing::RowBoundExcess(mm), 1e-12 * mm[0]) << theta;
      }
      std::printf(
          "sampled %.1f, %.1f; query %.2f: m01 %.5f (closed %.5f), m22 %.5f (closed %.5f)\n", a, b,
          theta, m[1] / m[0], m01, m[10] / m[0], m22);
    }
  }
}

TEST(MuellerQueryTest, FramesRotateAsStokesFrames) {
  absl::StatusOr<proto::BrdfSphere> s = Sphere(BlackDielectric(1.5), {40}, 16, 2);
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q = storage::BrdfQuery::Create(*s);
  ASSERT_TRUE(q.ok());
  const Vec3 in = DirectionFromAngles(40, 0), out = DirectionFromAngles(40, 180);
  std::vector<double> own(32), turned(32);
  ASSERT_TRUE((*q)->EvaluateMueller(Dir(40, 0), out, own.data()).ok());
  // x axes turned by 30 degrees (incident) and -50 degrees (exit) about the propagation.
  const Vec3 ki = -in, ko = out;
  Vec3 xi, yi, xo, yo;
  storage::StokesFrame(ki, Vec3(-1, 0, 0), &xi, &yi);
  storage::StokesFrame(ko, Vec3(-1, 0, 0), &xo, &yo);
  const double a = Radians(30), c = Radians(-50);
  const Vec3 ui = xi * std::cos(a) + yi * std::sin(a), uo = xo * std::cos(c) + yo * std::sin(c);
  ASSERT_TRUE((*q)->EvaluateMueller(in, out, ui, uo, turned.data()).ok());
  Mueller m;
  std::copy(own.begin(), own.begin() + 16, m.begin());
  const Mueller want = storage::Multiply(storage::FrameRotation(c),
                                         storage::Multiply(m, storage::FrameRotation(-a)));
  for (int k = 0; k < 16; ++k) EXPECT_NEAR(turned[size_t(k)], want[size_t(k)], 1e-12) << k;
  // Natural light's degree of polarization does not depend on the frames.
  Mueller t;
  std::copy(turned.begin(), turned.begin() + 16, t.begin());
  EXPECT_NEAR(testing::Dolp(t), testing::Dolp(m), 1e-12);
  // The same frames, given explicitly, change nothing.
  std::vector<double> same(32);
  ASSERT_TRUE((*q)->EvaluateMueller(in, out, xi, xo, same.data()).ok());
  for (int k = 0; k < 32; ++k) EXPECT_NEAR(same[size_t(k)], own[size_t(k)], 1e-15) << k;
}

TEST(MuellerQueryTest, InterpolatedMatricesAreRealizable) {
  // A rough coat over a Lambertian (Monte Carlo records, partly polarized, partly depolarized).
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m.mutable_backing()->mutable_reflectance()->add_wavelength_nm(500);
  m.mutable_backing()->mutable_reflectance()->add_value(0.6);
  proto::Layer* l = m.add_layers();
  l->set_index(1.5);
  l->set_thickness_um(10);
  l->mutable_top()->mutable_gaussian()->set_rms_height_um(0.5);
  l->mutable_top()->mutable_gaussian()->set_correlation_length_um(5);
  m.set_tile_width_um(100);
  absl::StatusOr<proto::BrdfSphere> s = Sphere(m, {20, 40, 60}, 4000);
  ASSERT_TRUE(s.ok()) << s.status();
  // The worst stored margin.
  double stored = INFINITY, stored_row = -INFINITY;
  for (const proto::IncidentSample& in : s->incident()) {
    for (const proto::CellRecord& r : in.records()) {
      for (int b = 0; b < s->wavelength_nm_size(); ++b) {
        Mueller mm;
        for (int k = 0; k < 16; ++k) mm[size_t(k)] = r.mueller(16 * b + k) / r.mueller(16 * b);
        stored = std::min(stored, testing::CloudeMinEigenvalue(mm));
        stored_row = std::max(stored_row, testing::RowBoundExcess(mm));
      }
    }
  }
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q = storage::BrdfQuery::Create(*s);
  ASSERT_TRUE(q.ok());
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = INFINITY, worst_row = -INFINITY;
  int lit = 0;
  std::vector<double> mb(16 * size_t((*q)->bins()));
  for (int i = 0; i < 2000; ++i) {
    const double ti = 20 + 40 * u(rng);
    const Vec3 out = DirectionFromAngles(Degrees(std::acos(u(rng))), 360 * u(rng));
    ASSERT_TRUE((*q)->EvaluateMueller(Dir(ti, 0), out, mb.data()).ok());
    for (int b = 0; b < (*q)->bins(); ++b) {
      Mueller mm;
      std::copy(mb.begin() + 16 * b, mb.begin() + 16 * b + 16, mm.begin());
      if (!(mm[0] > 0)) continue;
      ++lit;
      for (double& v : mm) v /= mb[16 * size_t(b)];
      worst = std::min(worst, testing::CloudeMinEigenvalue(mm));
      worst_row = std::max(worst_row, testing::RowBoundExcess(mm));
    }
  }
  std::printf(
      "%d interpolated matrices: worst Cloude margin %.3g of M00 (stored %.3g), worst row "
      "excess %.3g (stored %.3g)\n",
      lit, worst, stored, worst_row, stored_row);
  EXPECT_GT(lit, 1000);
  EXPECT_GE(worst, stored - 1e-12);
  EXPECT_LE(worst_row, std::max(stored_row, 0.0) + 1e-12);
}

}  // namespace
}  // namespace gonio::worker
