// Physics of the renderer's queries (issue 7): BrdfQuery's point values in a lobe's flanks and
// between sampled incident directions against the microfacet model of Walter et al. 2007
// (Beckmann alpha = 2 sigma / l, Smith G), for the reflected lobe of a rough interface and for
// the transmitted lobe of a rough interface over a clear half-space; reciprocity; and
// continuity of the interpolation through theta_i = 0 and across phi = 0/360. Traced with the
// real tracer (worker::TraceTask); one wavelength bin (a clear interface sends every bin the
// same way).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "gonio/storage/query.h"
#include "traced.h"
#include "walter.h"

namespace gonio::storage {
namespace {

constexpr double kMatrixIndex = 1.3;

std::shared_ptr<const BrdfQuery> Query(const proto::BrdfSphere& s) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(s);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : nullptr;
}

double Eval(const BrdfQuery& q, const Vec3& in, const Vec3& out) {
  std::vector<double> f(q.bins());
  absl::Status s = q.Evaluate(in, out, f.data());
  EXPECT_TRUE(s.ok()) << s;
  double m = 0;
  for (double v : f) m += v / f.size();
  return m;
}

// A rough interface over a clear half-space of the matrix's index: the transmitted lobe leaves
// through the backing.
proto::Material RoughOverClear(double rms_um) {
  proto::Material m = testing::Preset("rough-interface-3");
  m.set_name("rough-over-clear");
  m.mutable_layers(0)->mutable_top()->mutable_gaussian()->set_rms_height_um(rms_um);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(kMatrixIndex);
  return m;
}

// The largest relative Monte Carlo error, sqrt(variance) / ratio, of the records the samples
// within `spacing` degrees of the query's theta read `out` from (the query's Tr or Tt takes it
// into each sample's capture frame): the error the comparison allows on top of its tolerance.
double RecordError(const proto::BrdfSphere& s, const Vec3& in, const Vec3& out, double spacing) {
  const proto::Direction a = AnglesOf(in);
  const bool t = out.z < 0;
  const Rotation q =
      t ? TransmissionTransform(a.theta_deg(), a.phi_deg(), s.ambient_index(), s.backing_index())
        : ReflectionTransform(a.theta_deg(), a.phi_deg());
  const Vec3 v = ToCaptureFrame(q, out);
  double worst = 0;
  for (const proto::IncidentSample& in_s : s.incident()) {
    if (std::abs(in_s.incident().theta_deg() - a.theta_deg()) >= spacing) continue;
    for (const proto::CellRecord& r : in_s.records()) {
      if (r.transmitted() != t || !CellContains(r.key(), v) || !(r.ratio(0) > 0)) continue;
      worst = std::max(worst, std::sqrt(r.variance(0)) / r.ratio(0));
    }
  }
  return worst;
}

struct Comparison {
  int compared = 0, beyond_tol = 0;
  double worst = 0, worst_sigma = 0;
};

// Every point of the grid theta_o 0..theta_max step 5, phi_o every 20 (theta from -z for the BTDF)
// where the model exceeds 10% of its peak over the grid: |captured / model - 1| <= tol, as
// issue 7 states it. Prints the points beyond tol, with the Monte Carlo error of the records
// read (RecordError).
template <typename Model>
Comparison CompareGrid(const proto::BrdfSphere& sphere, const BrdfQuery& q, const Vec3& in,
                       bool transmitted, double tol, double spacing, const Model& model,
                       int theta_max = 60) {
  std::vector<std::array<double, 3>> pts;
  double peak = 0;
  for (int t = 0; t <= theta_max; t += 5) {
    for (int p = 0; p < 360; p += 20) {
      const Vec3 o = DirectionFromAngles(transmitted ? 180.0 - t : t, p);
      const double m = model(in, o);
      peak = std::max(peak, m);
      pts.push_back({double(t), double(p), m});
    }
  }
  Comparison c;
  for (const auto& [t, p, m] : pts) {
    if (m < 0.1 * peak) continue;
    const Vec3 o = DirectionFromAngles(transmitted ? 180.0 - t : t, p);
    const double f = Eval(q, in, o);
    const double rel = f / m - 1.0;
    const double sigma = RecordError(sphere, in, o, spacing);
    ++c.compared;
    c.worst = std::max(c.worst, std::abs(rel));
    c.worst_sigma = std::max(c.worst_sigma, sigma);
    if (std::abs(rel) > tol) {
      ++c.beyond_tol;
      std::printf("  (%2.0f, %3.0f): model %.5f captured %.5f rel %+.3f (record error %.3f)\n", t,
                  p, m, f, rel, sigma);
    }
    EXPECT_NEAR(f, m, tol * m) << "theta_o " << t << " phi_o " << p;
  }
  std::printf(
      "%d grid points above 10%% of the peak: worst %.3f, %d beyond %.2f; largest "
      "record error %.3f\n",
      c.compared, c.worst, c.beyond_tol, tol, c.worst_sigma);
  return c;
}

// The records themselves against the model: each reflected record's ratio (the fraction of the
// incident power its cell caught, eq. 9) against the integral of the model's f cos(theta_o)
// over the cell (taken to the surface frame, clipped to the upper hemisphere; 16 x 16
// stratified points per fan triangle, Arvo's map). This is the tracer's physics alone: no point
// value, no interpolation. The cells are grouped by their mean model BRDF as a fraction of the
// largest (bands from the peak down to 10% of it, the flanks), and per band the records' summed
// ratio is compared with the model's summed integral. Returns the worst band's relative error.
// The integral of the model's f cos(theta_o) over reflected cell `key` of a sample whose Tr is
// q (taken to the surface frame, clipped to the upper hemisphere; 16 x 16 stratified points per
// fan triangle, Arvo's map), and the cell's projected solid angle.
template <typename Model>
void ModelOverCell(CellKey key, const Rotation& q, const Vec3& in, const Model& model,
                   double* integral, double* projected) {
  const Triangle t = CellTriangle(key);
  const Triangle s{q.ApplyInverse(t.a), q.ApplyInverse(t.b), q.ApplyInverse(t.c)};
  const SphericalPolygon poly = ClipToHemisphere(s, true);
  *integral = *projected = 0;
  for (int k = 1; k + 1 < poly.n; ++k) {
    const Triangle fan{poly.v[0], poly.v[k], poly.v[k + 1]};
    const double omega = SolidAngle(fan);
    constexpr int kN = 16;
    for (int a = 0; a < kN; ++a) {
      for (int b = 0; b < kN; ++b) {
        const Vec3 o = SampleSphericalTriangle(fan, (a + 0.5) / kN, (b + 0.5) / kN);
        *integral += model(in, o) * o.z * omega / (kN * kN);
        *projected += o.z * omega / (kN * kN);
      }
    }
  }
}

template <typename Model>
double CompareRecordBands(const proto::IncidentSample& sample, const Vec3& in, const Model& model) {
  const Rotation q =
      ReflectionTransform(sample.incident().theta_deg(), sample.incident().phi_deg());
  struct Rec {
    double mean_model, ratio, model, variance;
  };
  std::vector<Rec> recs;
  double peak = 0;
  for (const proto::CellRecord& r : sample.records()) {
    if (r.transmitted()) continue;
    double integral = 0, projected = 0;
    ModelOverCell(r.key(), q, in, model, &integral, &projected);
    if (!(projected > 0)) continue;
    recs.push_back({integral / projected, r.ratio(0), integral, r.variance(0)});
    peak = std::max(peak, integral / projected);
  }
  double worst = 0;
  const double edges[] = {2.0, 0.8, 0.6, 0.4, 0.25, 0.15, 0.1};
  for (int band = 0; band + 1 < 7; ++band) {
    double ratio = 0, model_sum = 0, variance = 0;
    int n = 0;
    for (const Rec& r : recs) {
      if (r.mean_model < edges[band + 1] * peak || r.mean_model >= edges[band] * peak) continue;
      ratio += r.ratio;
      model_sum += r.model;
      variance += r.variance;
      ++n;
    }
    if (n == 0) continue;
    const double rel = ratio / model_sum - 1.0;
    worst = std::max(worst, std::abs(rel));
    std::printf(
        "  cells with mean model %.2f-%.2f of the peak: %3d records, summed ratio %.5e vs model "
        "%.5e: %+.4f (Monte Carlo error %.4f)\n",
        edges[band + 1], std::min(edges[band], 1.0), n, ratio, model_sum, rel,
        std::sqrt(variance) / ratio);
  }
  return worst;
}

double Brdf03(const Vec3& i, const Vec3& o) { return testing::WalterBrdf(i, o, 0.3, kMatrixIndex); }
double Btdf06(const Vec3& i, const Vec3& o) { return testing::WalterBtdf(i, o, 0.6, kMatrixIndex); }
double Brdf015(const Vec3& i, const Vec3& o) {
  return testing::WalterBrdf(i, o, 0.15, kMatrixIndex);
}

// Points in the flanks: rough-interface-3 (alpha 0.3) sampled at theta 30 with 10^6 rays, eval
// from (30, 180) within 10% of Walter at every grid point above 10% of the model's peak, as
// issue 7 states it (5.3% seen). The plan has one azimuth, so every ray meets the 2 mm tile
// turned by its own random azimuth (SamplingPlan.azimuth_average): the records hold the BRDF
// averaged over the tile's orientations. Without that the one realised height field shows
// through: 3 of 157 points 10-11.5% off, the worst cell's record 10.3% below Walter's integral
// over it at 1.2% ray error (the tile holds ~10^4 correlation areas, and a flank cell that
// catches ~1% of the facets sees a few hundred of them; other height-field seeds move that
// cell by several percent).
TEST(QueryPhysics, RoughInterfaceFlanksMatchWalter) {
  const proto::Material m = testing::Preset("rough-interface-3");
  const BrdfDatabase db = testing::TraceJob(m, testing::MakePlan({30}, 1000000, 1));
  const auto q = Query(db.sphere);
  ASSERT_NE(q, nullptr);
  std::printf("rough-interface-3 BRDF at 30, eval from (30, 180):\n");
  const Comparison c =
      CompareGrid(db.sphere, *q, DirectionFromAngles(30, 180), false, 0.10, 1.0, Brdf03);
  EXPECT_GT(c.compared, 100);
  // The tracer itself is right there: the records of the flanks, summed per band of the model's
  // value, match Walter within 3% (1.9% seen at 10^6 rays, the largest in the band at the peak;
  // Walter with alpha 0.31 instead of 0.3 fails it: 8.9% off in the lowest band, 4.6% in 0.6-0.8);
  // what stays off at single points is the query's reconstruction inside the coarse cells of the
  // flanks.
  std::printf("rough-interface-3 records at 30 against Walter's integral over each cell:\n");
  EXPECT_LT(CompareRecordBands(db.sphere.incident(0), DirectionFromAngles(30, 0), Brdf03), 0.03);

  // The reconstruction alone: the same cells, each record's ratio replaced by Walter's exact
  // integral over the cell, so the point value's error is the only one left. Within 5% at
  // every grid point (3.2% seen with the quadratic point value; the former linear one from
  // inverse-distance vertex values is 8.6% off there, 9.4% on a 1-degree grid).
  proto::BrdfSphere exact = db.sphere;
  const Rotation tr = ReflectionTransform(30, 0);
  for (proto::CellRecord& r : *exact.mutable_incident(0)->mutable_records()) {
    if (r.transmitted()) continue;
    double integral = 0, projected = 0;
    ModelOverCell(r.key(), tr, DirectionFromAngles(30, 0), Brdf03, &integral, &projected);
    r.set_ratio(0, integral);
    r.set_variance(0, 0);
  }
  const auto qe = Query(exact);
  ASSERT_NE(qe, nullptr);
  std::printf("the same cells holding Walter's exact cell integrals:\n");
  CompareGrid(exact, *qe, DirectionFromAngles(30, 180), false, 0.05, 1.0, Brdf03);
}

// The transmitted lobe of a rough interface over a clear half-space of index 1.3, against
// Walter's BTDF on the same grid (theta_o from -z), within 10% at every point, as issue 7 states
// it (10^6 rays: the worst point 7.8%, the records read within 8.8%). The
// RMS height is 6 um (alpha 0.6): refraction into n = 1.3 narrows the lobe about fourfold, and
// alpha 0.3 leaves only two grid points above a tenth of its peak.
TEST(QueryPhysics, TransmittedLobeMatchesWalterBtdf) {
  const BrdfDatabase db = testing::TraceJob(RoughOverClear(6), testing::MakePlan({30}, 1000000, 1));
  const auto q = Query(db.sphere);
  ASSERT_NE(q, nullptr);
  const Vec3 in = DirectionFromAngles(30, 180);
  // The model's transmittance against the capture's, for the record.
  double model_t = 0;
  for (int a = 0; a < 180; ++a) {
    for (int b = 0; b < 360; ++b) {
      const double t = 90 + (a + 0.5) * 0.5;
      const Vec3 o = DirectionFromAngles(t, b + 0.5);
      model_t += Btdf06(in, o) * std::abs(o.z) * std::sin(Radians(t)) * Radians(0.5) * Radians(1.0);
    }
  }
  absl::StatusOr<Albedo> a = q->AlbedoAt(in);
  ASSERT_TRUE(a.ok());
  std::printf("transmittance: model %.4f, captured %.4f\n", model_t, a->transmittance[0]);
  EXPECT_NEAR(a->transmittance[0], model_t, 0.03 * model_t);
  std::printf("rough interface over clear, BTDF at 30 from (30, 180):\n");
  const Comparison c = CompareGrid(db.sphere, *q, in, true, 0.10, 1.0, Btdf06);
  EXPECT_GT(c.compared, 10);
}

// Between samples: rough-interface-1.5 (alpha 0.15) sampled at 0, 10, ..., 60 (3 * 10^5 rays
// each); the BRDF interpolated at 35 against the model within 15% wherever it exceeds 10% of
// its peak (theta_o up to 85), as issue 7 states it: 11.0% seen. With the samples mixed
// linearly instead of log-linearly in brightness (query.cpp) 14.1%, at theta_o 65 beyond the
// former grid's 60, where Walter's own values at 30 and 40 taken through Tr average ~20% above
// its value at 35; 19.1% without orientation averaging, where the two bracketing samples'
// records were already 15% and 19.5% off Walter. And the interpolated albedo within 5% of a
// run sampled at 35 directly.
TEST(QueryPhysics, RoughInterfaceBetweenSamples) {
  const proto::Material m = testing::Preset("rough-interface-1.5");
  const BrdfDatabase db =
      testing::TraceJob(m, testing::MakePlan({0, 10, 20, 30, 40, 50, 60}, 300000, 1));
  const auto q = Query(db.sphere);
  ASSERT_NE(q, nullptr);
  const Vec3 in = DirectionFromAngles(35, 180);
  std::printf("rough-interface-1.5 BRDF interpolated at 35 from (35, 180):\n");
  const Comparison c = CompareGrid(db.sphere, *q, in, false, 0.15, 10.0, Brdf015, 85);
  EXPECT_GT(c.compared, 10);
  const BrdfDatabase direct = testing::TraceJob(m, testing::MakePlan({35}, 300000, 1));
  absl::StatusOr<Albedo> interpolated = q->AlbedoAt(in);
  absl::StatusOr<Albedo> sampled = ComputeAlbedo(direct.sphere, 35, 0);
  ASSERT_TRUE(interpolated.ok() && sampled.ok());
  std::printf("albedo at 35: interpolated %.5f, sampled %.5f\n", interpolated->reflectance[0],
              sampled->reflectance[0]);
  EXPECT_NEAR(interpolated->reflectance[0], sampled->reflectance[0],
              0.05 * sampled->reflectance[0]);
}

// Between samples up to the horizon: rough-interface-3 sampled at 30 and 40, interpolated at 35,
// against the same surface sampled at 35 directly (10^6 rays each, cells capped at level 5), at
// every grid point theta_o 0..80 step 5, phi_o every 20, where the direct value exceeds 10% of
// its largest: within 15% (13.0% seen, at (80, 160)). This is the interpolation's own error,
// the tracer's multiple scattering (10-25% above Walter near grazing) being in both. The
// paper's line-up with a linear mix fails it from theta_o 60 on (19-37% above the direct
// run in the plane at 60-80: with Walter's own values through Tr it stands 15% above at 60 and
// 39% at 80), and dropping the sample whose lined-up direction falls below its horizon, as
// the query did, gave -56% at (85, 180). The 85 degree row is left out: there the direct run's
// own mirror pairs (85, 160) and (85, 200) differ by 30% (horizon cells).
TEST(QueryPhysics, RoughInterfaceBetweenSamplesUpToTheHorizon) {
  const proto::Material m = testing::Preset("rough-interface-3");
  proto::SamplingPlan plan = testing::MakePlan({30, 40}, 1000000, 1);
  plan.set_max_level(5);
  proto::SamplingPlan direct_plan = testing::MakePlan({35}, 1000000, 1);
  direct_plan.set_max_level(5);
  const BrdfDatabase db = testing::TraceJob(m, plan);
  const BrdfDatabase direct = testing::TraceJob(m, direct_plan);
  const auto q = Query(db.sphere);
  const auto qd = Query(direct.sphere);
  ASSERT_NE(q, nullptr);
  ASSERT_NE(qd, nullptr);
  const Vec3 in = DirectionFromAngles(35, 0);
  std::vector<std::array<double, 3>> pts;
  double peak = 0;
  for (int t = 0; t <= 80; t += 5) {
    for (int p = 0; p < 360; p += 20) {
      const double d = Eval(*qd, in, DirectionFromAngles(t, p));
      peak = std::max(peak, d);
      pts.push_back({double(t), double(p), d});
    }
  }
  int compared = 0;
  double worst = 0;
  for (const auto& [t, p, d] : pts) {
    if (d < 0.1 * peak) continue;
    const double f = Eval(*q, in, DirectionFromAngles(t, p));
    const double rel = f / d - 1;
    ++compared;
    worst = std::max(worst, std::abs(rel));
    if (std::abs(rel) > 0.05) {
      std::printf("  (%2.0f, %3.0f): direct %.5f interpolated %.5f rel %+.3f\n", t, p, d, f, rel);
    }
    EXPECT_NEAR(f, d, 0.15 * d) << "theta_o " << t << " phi_o " << p;
  }
  std::printf("%d grid points above 10%% of the direct peak: worst %.3f\n", compared, worst);
  EXPECT_GT(compared, 90);
}

// Reciprocity: rough-interface-3 sampled at 0, 10, ..., 80 with 10^6 rays; for every pair of
// sampled thetas (relative azimuths 180 down to 120 in steps of 5) where both values exceed 10%
// of the largest, f(a -> b) and f(b -> a) agree within 10%, as issue 7 states it (4.3% seen at the
// default seed, 4.8-6.6% at seeds 1-3). Both are read at sampled directions (no interpolation over
// incident direction); the largest values are the forward-grazing ones, so the pairs compared are
// the grazing ones, where the records stand 10-25% above Walter (light reflected twice, which
// Walter's single-scattering model leaves out) -- reciprocally: on uniform level-4 cells the
// two directions' records over Walter's cell integrals agree within 3%.
// The plan caps the cells at level 5 (~3 degrees): the noise-aware subdivision would take the
// peak near grazing to level 6, whose records carry 3-5% ray error each and, chosen for
// splitting partly by their own noise, stand up to 2.5 sigma off their neighbours, which puts
// the worst pair at 12-15% (seeds 1-3). Without orientation averaging the worst is 6.5-10%
// at level 5 and 16-20% at the default levels (a 2 mm tile is one realisation, and the query
// reads the reverse pair from the tile turned by the pair's azimuth).
TEST(QueryPhysics, ReciprocityOnRoughInterface3) {
  const proto::Material m = testing::Preset("rough-interface-3");
  std::vector<double> thetas;
  for (int t = 0; t <= 80; t += 10) thetas.push_back(t);
  proto::SamplingPlan plan = testing::MakePlan(thetas, 1000000, 1);
  plan.set_max_level(5);
  const BrdfDatabase db = testing::TraceJob(m, plan);
  const auto q = Query(db.sphere);
  ASSERT_NE(q, nullptr);
  struct Pair {
    double a, b, dphi, fab, fba, sigma;
  };
  std::vector<Pair> pairs;
  double peak = 0;
  for (double a : thetas) {
    for (double b : thetas) {
      if (b <= a) continue;
      for (double dphi = 180; dphi >= 120; dphi -= 5) {
        const Vec3 wa = DirectionFromAngles(a, 0), wb = DirectionFromAngles(b, dphi);
        const double fab = Eval(*q, wa, wb), fba = Eval(*q, wb, wa);
        const double sigma =
            std::hypot(RecordError(db.sphere, wa, wb, 1.0), RecordError(db.sphere, wb, wa, 1.0));
        pairs.push_back({a, b, dphi, fab, fba, sigma});
        peak = std::max({peak, fab, fba});
      }
    }
  }
  int compared = 0;
  double worst = 0;
  for (const Pair& p : pairs) {
    if (p.fab < 0.1 * peak || p.fba < 0.1 * peak) continue;
    ++compared;
    const double rel = p.fab / p.fba - 1.0;
    worst = std::max(worst, std::abs(rel));
    std::printf("  %2.0f <-> %2.0f (dphi %3.0f): %.5f %.5f rel %+.3f (record errors %.3f)\n", p.a,
                p.b, p.dphi, p.fab, p.fba, rel, p.sigma);
    EXPECT_NEAR(p.fab, p.fba, 0.10 * std::max(p.fab, p.fba)) << p.a << " " << p.b << " " << p.dphi;
  }
  std::printf("reciprocity: %d pairs above 10%% of the peak, worst %.3f\n", compared, worst);
  EXPECT_GE(compared, 8);

  // The query's own share: the same cells holding Walter's exact integrals (a reciprocal
  // model), the same pairs within 3% (0.6% seen).
  proto::BrdfSphere exact = db.sphere;
  for (proto::IncidentSample& s : *exact.mutable_incident()) {
    const double th = s.incident().theta_deg();
    const Rotation tr = ReflectionTransform(th, s.incident().phi_deg());
    for (proto::CellRecord& r : *s.mutable_records()) {
      if (r.transmitted()) continue;
      double integral = 0, projected = 0;
      ModelOverCell(r.key(), tr, DirectionFromAngles(th, s.incident().phi_deg()), Brdf03, &integral,
                    &projected);
      r.set_ratio(0, integral);
    }
  }
  const auto qe = Query(exact);
  ASSERT_NE(qe, nullptr);
  double worst_exact = 0;
  for (const Pair& p : pairs) {
    if (p.fab < 0.1 * peak || p.fba < 0.1 * peak) continue;
    const Vec3 wa = DirectionFromAngles(p.a, 0), wb = DirectionFromAngles(p.b, p.dphi);
    const double fab = Eval(*qe, wa, wb), fba = Eval(*qe, wb, wa);
    worst_exact = std::max(worst_exact, std::abs(fab / fba - 1));
    EXPECT_NEAR(fab, fba, 0.03 * std::max(fab, fba)) << "exact " << p.a << " " << p.b;
  }
  std::printf("reciprocity of Walter's exact cell integrals: worst %.3f\n", worst_exact);
}

// Continuity: a sphere sampled at theta 0, 10, 20 and phi 0, 90, 180, 270 (the plan does not
// list 360). Through theta_i = 0 the value does not depend on the phi the query comes from
// (1e-6 degrees off the normal agrees with the normal within 1e-5), and across phi = 0/360 it
// is continuous; phi between 270 and 360 is inside the range.
TEST(QueryPhysics, ContinuousThroughNormalIncidenceAndAcrossPhiZero) {
  proto::SamplingPlan plan = testing::MakePlan({0, 10, 20}, 4000, 2, {0, 90, 180, 270});
  plan.set_power_threshold(1e-3);
  const BrdfDatabase db = testing::TraceJob(testing::ClearOverLambertian(1.5, 1.0, 0.6), plan);
  const auto q = Query(db.sphere);
  ASSERT_NE(q, nullptr);
  // Outgoing directions off the cells' edges: the point value conserves each cell's flux, so it
  // can step across an edge by the difference of the two cells' scales (an octant boundary of
  // the theta = 0 samples' frames, e.g. out (10, 0), is such an edge).
  const std::vector<Vec3> outs = {DirectionFromAngles(10, 7), DirectionFromAngles(30, 100),
                                  DirectionFromAngles(60, 250), DirectionFromAngles(85, 13)};
  double worst = 0;
  for (const Vec3& o : outs) {
    const double f0 = Eval(*q, DirectionFromAngles(0, 0), o);
    ASSERT_GT(f0, 0);
    for (double phi : {0.0, 45.0, 135.0, 300.0}) {
      const double e = Eval(*q, DirectionFromAngles(1e-6, phi), o);
      worst = std::max(worst, std::abs(e / f0 - 1));
      EXPECT_NEAR(e, f0, 1e-5 * f0) << "theta_i 1e-6, phi_i " << phi;
      EXPECT_EQ(Eval(*q, DirectionFromAngles(0, phi), o), f0);
    }
    for (double theta : {5.0, 15.0}) {
      const double at0 = Eval(*q, DirectionFromAngles(theta, 0), o);
      const double below = Eval(*q, DirectionFromAngles(theta, 360 - 1e-6), o);
      const double above = Eval(*q, DirectionFromAngles(theta, 1e-6), o);
      worst = std::max({worst, std::abs(below / at0 - 1), std::abs(above / at0 - 1)});
      EXPECT_NEAR(below, at0, 1e-5 * at0) << theta;
      EXPECT_NEAR(above, at0, 1e-5 * at0) << theta;
      EXPECT_TRUE(q->CheckIncident(DirectionFromAngles(theta, 315)).ok());
    }
  }
  std::printf("continuity: largest relative step over 1e-6 degrees %.2e\n", worst);
}

}  // namespace
}  // namespace gonio::storage
