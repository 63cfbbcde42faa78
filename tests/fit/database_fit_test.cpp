// Fits of traced presets (issue 11, Must show "Fit"): databases made with the real `gonio run`
// (embedded coordinator and worker) at small ray counts, fitted in process through gonio::fit
// and through `gonio fit --json`.
//
// Why alpha = 2 sigma / l is the Beckmann roughness of the rough-interface presets. The worker's
// height field (worker/height_field.h) is Gaussian with autocorrelation C(tau) = sigma^2
// exp(-tau^2 / l^2) (DESIGN.md; its spectral density exp(-k^2 l^2 / 4) is the filter it applies).
// A slope dh/dx of a stationary Gaussian field is Gaussian with variance -C''(0) = 2 sigma^2 /
// l^2 per axis, independent of dh/dy. The Beckmann distribution D = exp(-tan^2 theta_h / alpha^2)
// / (pi alpha^2 cos^4 theta_h) (Walter et al. eq. 25) is that of slopes (p, q) = -tan theta_h
// (cos phi, sin phi) distributed as exp(-(p^2 + q^2) / alpha^2) / (pi alpha^2): variance
// alpha^2 / 2 per axis. Equal variances give alpha^2 / 2 = 2 sigma^2 / l^2, alpha = 2 sigma / l
// (0.3 for rough-interface-3: sigma 3 um, l 20 um). The faceted surface (grid spacing l / 8 or
// finer) has finite-difference slopes of variance 2 (C(0) - C(d)) / d^2, lower by a factor
// 1 - d^2 / (2 l^2) > 0.992: alpha is 0.3 within 0.4%. (sqrt(2) sigma / l would be the RMS slope
// per axis, and 2 sigma / l the RMS slope magnitude sqrt(<p^2 + q^2>); only with the other
// convention C = sigma^2 exp(-tau^2 / (2 l^2)) is alpha = sqrt(2) sigma / l.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/fit/fit.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"

namespace gonio::fit {
namespace {

absl::StatusOr<FitResult> FitFile(const std::string& path, Distribution d) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  if (!q.ok()) return q.status();
  FitOptions options;
  options.distribution = d;
  absl::StatusOr<FitData> data = CollectFitData(**q, options);
  if (!data.ok()) return data.status();
  return FitBrdf(*data, options);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

void PrintFit(const FitResult& r) {
  std::printf(
      "%s: alpha %.4f index %.4f rms_error %.4f (%.4g /sr) chi2/dof %.3g, %d cells, "
      "converged %d\n",
      DistributionName(r.distribution).c_str(), r.alpha, r.index, r.rms_error, r.rms_error_per_sr,
      r.chi2_per_dof, r.cells, r.converged);
  for (const AlbedoComparison& a : r.albedo) {
    std::printf("  theta %2.0f: albedo database %.5f fit %.5f (%+.2f%%)\n", a.theta_deg,
                Mean(a.database), Mean(a.fit), 100 * (Mean(a.fit) / Mean(a.database) - 1));
  }
}

// Issue 11: on rough-interface-3 the Beckmann fit recovers alpha within 10% of 2 sigma / l = 0.3
// and the index within 0.05 of 1.3; `gonio fit --json` prints the same fit.
TEST(DatabaseFit, RoughInterfaceBeckmannRecoversAlphaAndIndex) {
  testing::TempDir dir;
  const testing::CommandResult run =
      testing::Gonio({"run", "rough-interface-3", "--theta", "0,20,40,60", "--rays", "20000",
                      "--wavelengths", "2", "--quiet", "-o", "ri3.db"},
                     dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  absl::StatusOr<FitResult> r = FitFile(dir.File("ri3.db"), Distribution::kBeckmann);
  ASSERT_TRUE(r.ok()) << r.status();
  PrintFit(*r);
  const double alpha = 2.0 * 3.0 / 20.0;
  EXPECT_NEAR(r->alpha, alpha, 0.1 * alpha);
  EXPECT_NEAR(r->index, 1.3, 0.05);
  EXPECT_FALSE(r->alpha_at_bound);
  EXPECT_FALSE(r->eta_at_bound);

  const testing::CommandResult fit = testing::Gonio({"fit", "ri3.db", "--json"}, dir.path());
  ASSERT_EQ(fit.exit_code, 0) << fit.Describe();
  const testing::Json j = testing::ParseJson(fit.out);
  EXPECT_EQ(j["model"].string, "beckmann");
  EXPECT_NEAR(j["alpha"].number, r->alpha, 1e-6);
  EXPECT_NEAR(j["index"].number, r->index, 1e-6);
  EXPECT_NEAR(j["rms_error"].number, r->rms_error, 1e-6);
  EXPECT_EQ(j["diffuse"].Numbers().size(), 2u);
  EXPECT_EQ(j["wavelengths_nm"].Numbers().size(), 2u);
  EXPECT_EQ(j["albedo"].array.size(), 4u);

  const testing::CommandResult ggx =
      testing::Gonio({"fit", "ri3.db", "--model", "ggx", "--json"}, dir.path());
  ASSERT_EQ(ggx.exit_code, 0) << ggx.Describe();
  const testing::Json g = testing::ParseJson(ggx.out);
  std::printf("ggx: alpha %.4f index %.4f rms_error %.4f\n", g["alpha"].number, g["index"].number,
              g["rms_error"].number);
  EXPECT_EQ(g["model"].string, "ggx");
  EXPECT_GT(g["rms_error"].number, r->rms_error);  // the surface is Gaussian: Beckmann fits it
}

// Issue 11: a fitted paint reports its error, and the fit's directional albedo is within 3% of
// the database's (`gonio albedo`) at every sampled incident direction, through the real binary.
// The spectrum is the mean over the bins (each bin is printed; single bins deviate up to ~4.5%).
// What limits the agreement is the model, not the fit: the paint's body reflection rises with
// theta_i (light entering obliquely turns back before it reaches the black undercoat: +12% from
// 0 to 60 degrees on paint-rough-3), which a theta-independent Lambertian term cannot follow,
// and Walter's single-scattering lobe drops the light a facet sends below the horizon that the
// traced surface reflects again (the bare rough-interface-3 reflects 7% more at 60 degrees than
// its fit). paint-rough-1.5 comes within 2.9%; paint-rough-3 within 6% (+4.4% at 0, -5.7% at 60).
// 80000 rays: the default tree (one path a ray inside the paint) leaves ~0.5% of albedo noise
// (2% at 5000 rays and 1% at 20000 reached the limit: +4.4% and +3.5% at 0 degrees).
TEST(DatabaseFit, PaintFitReportsErrorAndMatchesAlbedo) {
  testing::TempDir dir;
  const testing::CommandResult run =
      testing::Gonio({"run", "paint-rough-1.5", "--theta", "0,20,40,60", "--rays", "80000",
                      "--quiet", "-o", "paint.db"},
                     dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  const testing::CommandResult fit = testing::Gonio({"fit", "paint.db", "--json"}, dir.path());
  ASSERT_EQ(fit.exit_code, 0) << fit.Describe();
  const testing::Json j = testing::ParseJson(fit.out);
  const double rms = j["rms_error"].number;
  std::printf("paint-rough-1.5: alpha %.4f index %.4f rms_error %.4f chi2/dof %.3g\n",
              j["alpha"].number, j["index"].number, rms, j["chi2_per_dof"].number);
  EXPECT_GT(rms, 0.0);
  EXPECT_LT(rms, 0.5);
  const std::vector<double> diffuse = j["diffuse"].Numbers();
  ASSERT_EQ(diffuse.size(), 20u);
  // A blue paint: its diffuse albedo peaks in the blue (440-500 nm), far above the red.
  EXPECT_GT(diffuse[4], 5 * diffuse[14]);
  ASSERT_EQ(j["albedo"].array.size(), 4u);
  for (const testing::Json& a : j["albedo"].array) {
    const double theta = a["theta_deg"].number;
    char t[16];
    std::snprintf(t, sizeof t, "%g", theta);
    const testing::CommandResult albedo =
        testing::Gonio({"albedo", "paint.db", "--theta", t, "--json"}, dir.path());
    ASSERT_EQ(albedo.exit_code, 0) << albedo.Describe();
    const std::vector<double> db = testing::ParseJson(albedo.out)["reflectance"].Numbers();
    const std::vector<double> fitted = a["fit"].Numbers();
    ASSERT_EQ(db.size(), fitted.size());
    double worst_bin = 0;
    for (size_t b = 0; b < db.size(); ++b) {
      worst_bin = std::max(worst_bin, std::abs(fitted[b] / db[b] - 1));
    }
    const double m_db = Mean(db), m_fit = Mean(fitted);
    std::printf("  theta %2.0f: albedo gonio albedo %.5f, fit %.5f (%+.2f%%; worst bin %.2f%%)\n",
                theta, m_db, m_fit, 100 * (m_fit / m_db - 1), 100 * worst_bin);
    EXPECT_NEAR(m_fit, m_db, 0.03 * m_db) << "theta " << theta;
  }
}

}  // namespace
}  // namespace gonio::fit
