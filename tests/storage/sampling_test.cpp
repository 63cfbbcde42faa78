// Importance sampling of the capture sphere (paper 3.5) on a diffuse-backed material traced with
// the real tracer: Sample against Pdf by a chi-square test, the pdf's integral, and Sample's
// value and pdf against Evaluate and Pdf.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <unordered_map>
#include <vector>

#include "gonio/storage/brdf.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/storage/sphere.h"
#include "traced.h"

namespace gonio::storage {
namespace {

// A clear layer over a Lambertian reflector, sampled at 20 and 30 degrees: a specular spike at
// the pole cells (the level cap is 6 here, so a quadrature can resolve the spike's cells) and
// diffuse light over the whole upper hemisphere, which Tr tilts across the capture frame's
// horizon, so many cells are clipped.
const proto::BrdfSphere& DiffuseSphere() {
  static const proto::BrdfSphere sphere = [] {
    const proto::Material m = testing::ClearOverLambertian(1.5, 1.0, 0.6);
    proto::SamplingPlan plan = testing::MakePlan({20, 30}, 200000, 4);
    plan.set_power_threshold(1e-3);
    plan.set_max_level(6);
    return testing::TraceJob(m, plan).sphere;
  }();
  return sphere;
}

proto::Direction In(double theta, double phi = 0) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

// The integral of Pdf over a surface-frame geodesic triangle, by recursive subdivision. A
// triangle is taken as flat (pdf value times solid angle) once it is at least kMinLevel deep,
// Pdf agrees at its three vertices and its centre, and no vertex of a common cell lies in it:
// then every cell edge that meets it crosses it from side to side and would have separated two
// of its vertices. Otherwise it is split, down to kMaxLevel, where the midpoint rule of its four
// children is taken (an error of at most a quarter of the pdf's jump times the solid angle, for
// the few triangles a cell edge crosses).
constexpr int kMinLevel = 7, kMaxLevel = 13;

bool Inside(const Triangle& t, const Vec3& p) {
  constexpr double kEps = 1e-12;  // vertices on an edge count for both sides
  return Dot(p, Cross(t.a, t.b)) >= -kEps && Dot(p, Cross(t.b, t.c)) >= -kEps &&
         Dot(p, Cross(t.c, t.a)) >= -kEps;
}

double IntegratePdf(const IncidentBrdf& f, const Triangle& t, int level,
                    const std::vector<Vec3>& corners) {
  std::vector<Vec3> inside;
  for (const Vec3& p : corners) {
    if (Inside(t, p)) inside.push_back(p);
  }
  const std::array<Triangle, 4> ch = Subdivide(t);
  if (level >= kMinLevel && inside.empty()) {
    const double v = f.Pdf(Normalize(t.a + t.b + t.c));
    if (f.Pdf(t.a) == v && f.Pdf(t.b) == v && f.Pdf(t.c) == v) return v * SolidAngle(t);
  }
  double sum = 0;
  for (int c = 0; c < 4; ++c) {
    sum += level + 1 >= kMaxLevel
               ? f.Pdf(Normalize(ch[c].a + ch[c].b + ch[c].c)) * SolidAngle(ch[c])
               : IntegratePdf(f, ch[c], level + 1, inside);
  }
  return sum;
}

std::vector<Vec3> CellCorners(const IncidentBrdf& f) {
  std::vector<Vec3> corners;
  for (const IncidentBrdf::Cell& c : f.common_cells()) {
    for (int i = 0; i < c.polygon.n; ++i) corners.push_back(c.polygon.v[i]);
  }
  return corners;
}

// Chi-square test of Sample against Pdf (pbrt's method): bins are the level-3 cells of the
// surface frame (not aligned with the rotated capture cells), each bin's expected count the
// integral of Pdf over it; bins expecting fewer than 5 are pooled. Passes at the 1% level, and
// the pdf integrates to 1 within 1e-3, at a sampled incident direction and between two.
TEST(Sampling, SampleMatchesPdfByChiSquareAndPdfIntegratesToOne) {
  const proto::BrdfSphere& sphere = DiffuseSphere();
  for (double theta : {30.0, 25.0}) {
    absl::StatusOr<IncidentBrdf> f = IncidentBrdf::Create(sphere, In(theta, 40));
    ASSERT_TRUE(f.ok()) << f.status();
    constexpr int kBinLevel = 3;
    const std::vector<Vec3> corners = CellCorners(*f);
    std::vector<CellKey> bins;
    std::vector<double> expected;
    double integral = 0;
    for (int r = 0; r < 8; ++r) {
      std::vector<CellKey> frontier = {RootKey(r)};
      for (int l = 0; l < kBinLevel; ++l) {
        std::vector<CellKey> next;
        for (CellKey k : frontier) {
          for (int c = 0; c < 4; ++c) next.push_back(ChildKey(k, c));
        }
        frontier = std::move(next);
      }
      for (CellKey k : frontier) {
        // The lower hemisphere holds nothing (an opaque backing): one check per bin suffices.
        const double p = r < 4 ? IntegratePdf(*f, CellTriangle(k), kBinLevel, corners) : 0.0;
        if (r >= 4) {
          EXPECT_EQ(f->Pdf(CellCenter(k)), 0.0);
        }
        bins.push_back(k);
        expected.push_back(p);
        integral += p;
      }
    }
    EXPECT_NEAR(integral, 1.0, 1e-3) << "theta " << theta;
    std::unordered_map<CellKey, size_t> bin_of;
    for (size_t b = 0; b < bins.size(); ++b) bin_of[bins[b]] = b;

    constexpr int kSamples = 1000000;
    std::vector<double> observed(bins.size(), 0.0);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    int empty = 0, mismatched = 0;
    for (int i = 0; i < kSamples; ++i) {
      const std::optional<BrdfSample> s = f->Sample(u(rng), u(rng), u(rng));
      if (!s) {
        ++empty;
        continue;
      }
      auto it = bin_of.find(LocateCell(s->direction, kBinLevel));
      ASSERT_NE(it, bin_of.end());
      const size_t index = it->second;
      observed[index] += 1;
      // Sample's pdf is Pdf's, away from rounding at cell edges.
      const double pdf = f->Pdf(s->direction);
      if (std::abs(pdf - s->pdf) > 1e-12 * s->pdf) ++mismatched;
    }
    EXPECT_LE(empty, kSamples / 100000);
    EXPECT_LE(mismatched, kSamples / 10000);
    double x2 = 0, pooled_e = 0, pooled_o = 0;
    int dof = -1;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double e = expected[b] * kSamples;
      if (e < 5) {
        pooled_e += e;
        pooled_o += observed[b];
        continue;
      }
      x2 += (observed[b] - e) * (observed[b] - e) / e;
      ++dof;
    }
    if (pooled_e >= 5) {
      x2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
      ++dof;
    }
    const double p = ChiSquareSurvival(dof, x2);
    std::printf(
        "theta %g: %zu common cells; pdf integral %.6f; chi-square %.1f, %d dof, "
        "p = %.3f; %d empty samples, %d pdf mismatches\n",
        theta, f->common_cells().size(), integral, x2, dof, p, empty, mismatched);
    EXPECT_GT(p, 0.01) << "theta " << theta;
  }
}

// Sample's value is Evaluate's, which is EvaluateBrdf's; the estimator f cos / pdf averages to
// the albedo.
TEST(Sampling, ValueIsEvaluateAndTheEstimatorGivesTheAlbedo) {
  const proto::BrdfSphere& sphere = DiffuseSphere();
  for (double theta : {20.0, 27.5}) {
    absl::StatusOr<IncidentBrdf> f = IncidentBrdf::Create(sphere, In(theta));
    ASSERT_TRUE(f.ok()) << f.status();
    absl::StatusOr<Albedo> albedo = InterpolatedAlbedo(sphere, theta, 0);
    ASSERT_TRUE(albedo.ok());
    EXPECT_EQ(f->reflectance(), albedo->reflectance);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0, 1);
    constexpr int kSamples = 200000;
    double estimate = 0;
    for (int i = 0; i < kSamples; ++i) {
      const std::optional<BrdfSample> s = f->Sample(u(rng), u(rng), u(rng));
      if (!s) continue;
      if (i % 100 == 0) {  // EvaluateBrdf is the slow, one-shot path
        const std::vector<double> v = f->Evaluate(s->direction);
        absl::StatusOr<std::vector<double>> e = EvaluateBrdf(sphere, In(theta), s->direction);
        ASSERT_TRUE(e.ok());
        for (int b = 0; b < f->bins(); ++b) {
          ASSERT_NEAR((*e)[b], s->value[b], 1e-9 * s->value[b]) << i;
          ASSERT_NEAR(v[b], s->value[b], 1e-9 * s->value[b]) << i;
        }
      }
      estimate += s->value[0] * std::abs(s->direction.z) / s->pdf;
    }
    estimate /= kSamples;
    // The clipped parts of cells (light the query's Tr tilts below the horizon) are not
    // sampled; their share is small.
    std::printf("theta %g: estimator of the albedo %.5f, interpolated albedo %.5f\n", theta,
                estimate, albedo->reflectance[0]);
    EXPECT_NEAR(estimate, albedo->reflectance[0], 0.02 * albedo->reflectance[0]);
  }
}

}  // namespace
}  // namespace gonio::storage
