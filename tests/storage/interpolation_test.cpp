// Interpolation over incident direction (paper 3.4): exact at the sampled directions, continuous
// between them, isotropic spheres rotated, bilinear in phi, and clear errors outside the range.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "gonio/storage/brdf.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "traced.h"

namespace gonio::storage {
namespace {

using ::testing::HasSubstr;

proto::Direction In(double theta, double phi = 0) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

// A diffuse-backed clear layer sampled at 0, 20 and 40 degrees, phi 0 only (isotropic).
const proto::BrdfSphere& Traced() {
  static const proto::BrdfSphere sphere = [] {
    proto::SamplingPlan plan = testing::MakePlan({0, 20, 40}, 50000, 4);
    plan.set_power_threshold(1e-3);
    return testing::TraceJob(testing::ClearOverLambertian(1.5, 1.0, 0.6), plan).sphere;
  }();
  return sphere;
}

Vec3 RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Normalize(Vec3(n(rng), n(rng), n(rng)));
}

// At a sampled direction the value is that direction's alone: bit for bit what a sphere
// holding only that sample gives. And it conserves every record's flux (eq. 9) up to its noise:
// over the record's cell, taken back to the surface frame by Tr^-1 and clipped to the upper
// hemisphere, the flux-weighted mean of the point value is the record's ratio over the cell's
// projected solid angle (here for the 30 records with most rays of each sample; a 4096-point rule
// per fan triangle, against the index's own rule rescaled to the exact projected solid angle).
TEST(Interpolation, ExactAtSampledDirections) {
  const proto::BrdfSphere& s = Traced();
  std::mt19937_64 rng(1);
  int checked = 0;
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    const proto::IncidentSample& sample = s.incident(k);
    const double theta = sample.incident().theta_deg();
    proto::BrdfSphere alone = s;
    alone.clear_incident();
    *alone.add_incident() = sample;
    for (int i = 0; i < 300; ++i) {
      Vec3 out = RandomDirection(rng);
      out.z = std::abs(out.z);
      absl::StatusOr<std::vector<double>> f = EvaluateBrdf(s, In(theta), out);
      absl::StatusOr<std::vector<double>> g = EvaluateBrdf(alone, In(theta), out);
      ASSERT_TRUE(f.ok() && g.ok()) << f.status() << g.status();
      EXPECT_EQ(*f, *g) << theta;
    }
    std::vector<const proto::CellRecord*> recs;
    for (const proto::CellRecord& r : sample.records()) {
      if (!r.transmitted()) recs.push_back(&r);
    }
    std::sort(recs.begin(), recs.end(),
              [](auto* x, auto* y) { return x->ray_count() > y->ray_count(); });
    recs.resize(std::min<size_t>(recs.size(), 30));
    const Rotation tr = ReflectionTransform(theta, 0);
    for (const proto::CellRecord* r : recs) {
      const Triangle c = CellTriangle(r->key());
      const SphericalPolygon p = ClipToHemisphere(
          {tr.ApplyInverse(c.a), tr.ApplyInverse(c.b), tr.ApplyInverse(c.c)}, true);
      double fw = 0, w = 0;
      for (int j = 1; j + 1 < p.n; ++j) {
        std::vector<Triangle> tris = {{p.v[0], p.v[j], p.v[j + 1]}};
        for (int l = 0; l < 6; ++l) {
          std::vector<Triangle> next;
          for (const Triangle& t : tris) {
            for (const Triangle& ch : Subdivide(t)) next.push_back(ch);
          }
          tris = std::move(next);
        }
        for (const Triangle& t : tris) {
          const Vec3 m = Normalize(t.a + t.b + t.c);
          const double wt = SolidAngle(t) * std::abs(m.z);
          fw += (*EvaluateBrdf(s, In(theta), m))[2] * wt;
          w += wt;
        }
      }
      const double projected = PolygonProjectedSolidAngle(p);
      const double expected = r->ratio(2) / projected;
      // Issue 26: the point values hold the part of a cell's difference from the shared values
      // that is not noise (James-Stein), so a cell's mean is its record's within one standard
      // error of the record (and the quadrature's 1e-3).
      const double sigma = std::sqrt(r->variance(2)) / projected;
      worst = std::max(worst, std::abs(fw / w - expected) / (1e-3 * expected + sigma));
      EXPECT_NEAR(fw / w, expected, 1e-3 * expected + sigma) << theta << " cell " << r->key();
      ++checked;
    }
  }
  std::printf(
      "flux conserved in %d cells: largest error %.2f of (1e-3 relative + one standard error)\n",
      checked, worst);
  EXPECT_GE(checked, 60);
}

// Between samples the interpolated BRDF follows the transformed outgoing direction: at a fixed
// direction v of the capture frame, f(theta, Tr(theta)^-1 v) is continuous in theta -- halving
// the step halves the largest change between neighbours -- and meets the sampled values at the
// ends. The albedo is linear between samples.
TEST(Interpolation, ContinuousBetweenSamples) {
  const proto::BrdfSphere& s = Traced();
  std::mt19937_64 rng(2);
  int checked = 0;
  for (int i = 0; i < 40; ++i) {
    const Vec3 v = RandomDirection(rng);
    auto f = [&](double theta) {
      const Vec3 out = ReflectionTransform(theta, 0).ApplyInverse(v);
      return (*EvaluateBrdf(s, In(theta), out))[1];
    };
    // Only where the direction stays above the horizon over the whole interval.
    if (ReflectionTransform(20, 0).ApplyInverse(v).z < 0.05 ||
        ReflectionTransform(40, 0).ApplyInverse(v).z < 0.05) {
      continue;
    }
    double jump[2] = {0, 0};
    for (int pass = 0; pass < 2; ++pass) {
      const double h = pass ? 0.05 : 0.1;
      for (double t = 20; t + h <= 40 + 1e-9; t += h) {
        jump[pass] = std::max(jump[pass], std::abs(f(t + h) - f(t)));
      }
    }
    const double scale = std::max(std::abs(f(20)), std::abs(f(40)));
    if (jump[0] > 1e-12 * scale) {
      EXPECT_NEAR(jump[1] / jump[0], 0.5, 0.1) << "direction " << i;
    }
    EXPECT_NEAR(f(20 + 1e-6), f(20), 1e-5 * scale);
    EXPECT_NEAR(f(40 - 1e-6), f(40), 1e-5 * scale);
    ++checked;
  }
  EXPECT_GT(checked, 5);
  const Albedo a20 = *ComputeAlbedo(s, 20, 0), a40 = *ComputeAlbedo(s, 40, 0);
  for (double x : {0.1, 0.5, 0.83}) {
    const Albedo a = *ComputeAlbedo(s, 20 + 20 * x, 0);
    for (int b = 0; b < 4; ++b) {
      EXPECT_NEAR(a.reflectance[b], (1 - x) * a20.reflectance[b] + x * a40.reflectance[b], 1e-15);
    }
  }
  std::printf("continuity checked along %d transformed directions\n", checked);
}

// One sampled azimuth: the sphere is isotropic, any phi is accepted, and the BRDF turns with the
// incident azimuth (the query's own Tr does the rotation).
TEST(Interpolation, IsotropicSpheresAreRotated) {
  const proto::BrdfSphere& s = Traced();
  std::mt19937_64 rng(3);
  for (double phi : {77.0, 200.0, -45.0, 359.0}) {
    const Albedo a = *ComputeAlbedo(s, 27, phi), b = *ComputeAlbedo(s, 27, 0);
    EXPECT_EQ(a.reflectance, b.reflectance);
    const double c = std::cos(Radians(phi)), sn = std::sin(Radians(phi));
    for (int i = 0; i < 50; ++i) {
      Vec3 out = RandomDirection(rng);
      out.z = std::abs(out.z);
      const Vec3 turned(c * out.x - sn * out.y, sn * out.x + c * out.y, out.z);
      const std::vector<double> f0 = *EvaluateBrdf(s, In(27, 0), out);
      const std::vector<double> f1 = *EvaluateBrdf(s, In(27, phi), turned);
      EXPECT_NEAR(f1[0], f0[0], 1e-9 * std::max(1.0, f0[0])) << phi << " " << i;
    }
  }
}

// The interpolated BRDF of IncidentBrdf (common cells) and of EvaluateBrdf (record by record)
// agree everywhere, between samples too.
TEST(Interpolation, CommonCellsGiveTheSameValues) {
  const proto::BrdfSphere& s = Traced();
  std::mt19937_64 rng(4);
  for (double theta : {0.0, 7.5, 20.0, 33.3}) {
    absl::StatusOr<IncidentBrdf> f = IncidentBrdf::Create(s, In(theta, 10));
    ASSERT_TRUE(f.ok()) << f.status();
    for (int i = 0; i < 500; ++i) {
      const Vec3 out = RandomDirection(rng);
      const std::vector<double> a = f->Evaluate(out);
      const std::vector<double> b = *EvaluateBrdf(s, In(theta, 10), out);
      for (int k = 0; k < 4; ++k) ASSERT_NEAR(a[k], b[k], 1e-9 * std::max(1.0, b[k])) << i;
    }
  }
}

// A hand-made sphere on a theta x phi grid, one root-sized record per direction (surface frame).
proto::BrdfSphere Grid(const std::vector<double>& thetas, const std::vector<double>& phis) {
  proto::BrdfSphere s;
  s.add_wavelength_nm(550);
  for (double t : thetas) {
    for (double p : phis) {
      proto::IncidentSample* in = s.add_incident();
      *in->mutable_incident() = In(t, p);
      in->set_rays(100);
      proto::CellRecord* r = in->add_records();
      r->set_key(RootKey(0));
      r->add_ratio(t + p / 1000);
      r->add_variance(0);
    }
  }
  return s;
}

TEST(Interpolation, BilinearInThetaAndPhi) {
  const proto::BrdfSphere s = Grid({20, 40}, {0, 90, 360});
  EXPECT_NEAR(ComputeAlbedo(s, 30, 45)->reflectance[0], 30 + 45.0 / 1000, 1e-12);
  EXPECT_NEAR(ComputeAlbedo(s, 25, 90)->reflectance[0], 25 + 90.0 / 1000, 1e-12);
  // Modulo 360 into the sampled azimuths [0, 360].
  EXPECT_NEAR(ComputeAlbedo(s, 40, -45)->reflectance[0], 40 + 315.0 / 1000, 1e-12);
  EXPECT_NEAR(ComputeAlbedo(s, 40, 450)->reflectance[0], 40 + 90.0 / 1000, 1e-12);
  EXPECT_EQ(ComputeAlbedo(s, 20, 90)->reflectance[0], 20 + 90.0 / 1000);  // sampled: exact
}

TEST(Interpolation, OutsideTheSampledRangeIsAClearError) {
  const proto::BrdfSphere& s = Traced();
  for (double theta : {40.5, -1.0, 89.0}) {
    const absl::Status st = ComputeAlbedo(s, theta, 0).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kOutOfRange) << theta;
    EXPECT_THAT(std::string(st.message()), HasSubstr("theta [0, 40] degrees"));
    EXPECT_THAT(std::string(st.message()), HasSubstr("isotropic"));
    EXPECT_EQ(EvaluateBrdf(s, In(theta), Vec3(0, 0, 1)).status().code(),
              absl::StatusCode::kOutOfRange);
    EXPECT_EQ(IncidentBrdf::Create(s, In(theta)).status().code(), absl::StatusCode::kOutOfRange);
  }
  EXPECT_TRUE(ComputeAlbedo(s, 40 + 1e-12, 0).ok());  // a rounding away from the end is in
  const proto::BrdfSphere grid = Grid({20, 40}, {0, 90});
  const absl::Status st = ComputeAlbedo(grid, 30, 100).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(std::string(st.message()), HasSubstr("phi [0, 90] modulo 360"));
  EXPECT_TRUE(ComputeAlbedo(grid, 30, 360 + 45).ok());
  // Not a grid.
  proto::BrdfSphere holes = grid;
  holes.mutable_incident()->RemoveLast();
  EXPECT_EQ(ComputeAlbedo(holes, 30, 45).status().code(), absl::StatusCode::kFailedPrecondition);
}

// Specular-frame transmitted records need Tt, which needs the material's indices: a sphere
// merged without them says so instead of guessing.
TEST(Interpolation, TtWithoutIndicesIsAFailedPrecondition) {
  const proto::Material m = testing::Preset("glass-pane");
  const proto::SamplingPlan plan = testing::MakePlan({10}, 100, 2);
  absl::StatusOr<proto::BrdfSphere> bare = MergeCaptureTrees(plan, testing::TraceTrees(m, plan));
  ASSERT_TRUE(bare.ok());
  const absl::Status st = EvaluateBrdf(*bare, In(10), DirectionFromAngles(170, 180)).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(st.message()), HasSubstr("ambient_index"));
  EXPECT_EQ(IncidentBrdf::Create(*bare, In(10)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(ComputeAlbedo(*bare, 10, 0).ok());  // the albedo needs no transform
  absl::StatusOr<proto::BrdfSphere> full = MergeCaptureTrees(m, plan, testing::TraceTrees(m, plan));
  ASSERT_TRUE(full.ok());
  EXPECT_TRUE(EvaluateBrdf(*full, In(10), DirectionFromAngles(170, 180)).ok());
  EXPECT_EQ(full->ambient_index(), 1.0);
  EXPECT_EQ(full->backing_index(), 1.0);
}

}  // namespace
}  // namespace gonio::storage
