// The solver on synthetic data whose answer is known: cell means of the Walter et al. reference
// BRDF (tests/storage/walter.h) plus a Lambertian spectrum, on the level-4 cells of the capture
// sphere's upper hemisphere, at three incident directions. The fit must give back the
// parameters the data were made with.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "gonio/fit/fit.h"
#include "gonio/fit/microfacet.h"
#include "gonio/storage/sphere.h"
#include "walter.h"

namespace gonio::fit {
namespace {

using BrdfFn = std::function<double(const Vec3& i, const Vec3& o)>;

// The |cos|-weighted mean of f over triangle t by the midpoint rule on its sub-triangles after
// `levels` subdivisions (a uniform rule, unlike the fit's adaptive one).
void CellMean(const storage::Triangle& t, int levels, const Vec3& i, const BrdfFn& f, double* fc,
              double* c) {
  if (levels == 0) {
    const Vec3 m = Normalize(t.a + t.b + t.c);
    if (m.z <= 0) return;
    const double w = storage::SolidAngle(t) * m.z;
    *fc += f(i, m) * w;
    *c += w;
    return;
  }
  for (const storage::Triangle& sub : storage::Subdivide(t)) CellMean(sub, levels - 1, i, f, fc, c);
}

FitData SyntheticData(const BrdfFn& specular, Distribution d, double alpha, double eta,
                      const std::vector<double>& rho, const FitOptions& options) {
  FitData data;
  data.material = "synthetic";
  for (size_t b = 0; b < rho.size(); ++b) data.wavelength_nm.push_back(450 + 100.0 * b);
  for (double theta : {0.0, 30.0, 60.0}) {
    FitIncident inc;
    inc.direction.set_theta_deg(theta);
    inc.in = DirectionFromAngles(theta, 0);
    inc.rays = 1000000;
    const double s = SpecularAlbedo(d, inc.in, alpha, eta);
    for (double r : rho) inc.reflectance.push_back(s + r);
    for (int root = 0; root < 4; ++root) {
      std::vector<storage::CellKey> keys = {storage::RootKey(root)};
      for (int level = 0; level < 4; ++level) {
        std::vector<storage::CellKey> next;
        for (storage::CellKey k : keys) {
          for (int c = 0; c < 4; ++c) next.push_back(storage::ChildKey(k, c));
        }
        keys = std::move(next);
      }
      for (storage::CellKey k : keys) {
        const storage::Triangle t = storage::CellTriangle(k);
        const storage::SphericalPolygon p = storage::ClipToHemisphere(t, true);
        if (p.n < 3) continue;
        double fc = 0, c = 0;
        CellMean(t, 4, inc.in, specular, &fc, &c);
        if (!(c > 0)) continue;
        std::vector<double> value;
        for (double r : rho) value.push_back(fc / c + r / kPi);
        FitCell cell = MakeFitCell(p, std::move(value), inc.in, options);
        if (!cell.points.empty()) inc.cells.push_back(std::move(cell));
      }
    }
    data.incident.push_back(std::move(inc));
  }
  return data;
}

void ExpectRecovered(const FitResult& r, double alpha, double eta, const std::vector<double>& rho,
                     double tolerance) {
  std::printf(
      "%s: alpha %.5f (made with %.3f), index %.5f (%.3f), rms error %.2e, "
      "%d cells\n",
      DistributionName(r.distribution).c_str(), r.alpha, alpha, r.index, eta, r.rms_error, r.cells);
  EXPECT_NEAR(r.alpha, alpha, tolerance * alpha);
  EXPECT_NEAR(r.index, eta, tolerance * eta);
  ASSERT_EQ(r.diffuse.size(), rho.size());
  for (size_t b = 0; b < rho.size(); ++b) {
    std::printf("  bin %zu: diffuse %.5f (made with %.3f)\n", b, r.diffuse[b], rho[b]);
    EXPECT_NEAR(r.diffuse[b], rho[b], tolerance * 0.1);
  }
  EXPECT_LT(r.rms_error, 1e-2);
  for (const AlbedoComparison& a : r.albedo) {
    for (size_t b = 0; b < a.fit.size(); ++b) EXPECT_NEAR(a.fit[b], a.database[b], 1e-3);
  }
}

TEST(SyntheticFit, RecoversBeckmannParametersOfTheWalterReference) {
  const double alpha = 0.25, eta = 1.45;
  const std::vector<double> rho = {0.1, 0.3, 0.02};
  FitOptions options;
  const FitData data = SyntheticData(
      [&](const Vec3& i, const Vec3& o) { return testing::WalterBrdf(i, o, alpha, eta); },
      Distribution::kBeckmann, alpha, eta, rho, options);
  absl::StatusOr<FitResult> r = FitBrdf(data, options);
  ASSERT_TRUE(r.ok()) << r.status();
  ExpectRecovered(*r, alpha, eta, rho, 0.01);
}

TEST(SyntheticFit, RecoversGgxParameters) {
  const double alpha = 0.12, eta = 1.6;
  const std::vector<double> rho = {0.0, 0.05};
  FitOptions options;
  options.distribution = Distribution::kGgx;
  const FitData data = SyntheticData(
      [&](const Vec3& i, const Vec3& o) {
        return SpecularBrdf(Distribution::kGgx, i, o, alpha, eta);
      },
      Distribution::kGgx, alpha, eta, rho, options);
  absl::StatusOr<FitResult> r = FitBrdf(data, options);
  ASSERT_TRUE(r.ok()) << r.status();
  ExpectRecovered(*r, alpha, eta, rho, 0.01);
}

}  // namespace
}  // namespace gonio::fit
