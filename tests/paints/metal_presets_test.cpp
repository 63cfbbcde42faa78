// Issue 28 item 5: the presets with real optical constants -- gold-film, chrome, metallic-silver,
// pearl-rutile -- against closed forms where there is one, pearl-rutile's cost against the
// pearl's, and the paper's figure presets left with constant indices.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include "gonio/client/presets.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/storage/brdf.h"
#include "gonio/worker/coherence.h"
#include "paint_util.h"
#include "thin_stack.h"

namespace gonio::paints {
namespace {

using C = std::complex<double>;

const char* const kMetalPresets[] = {"gold-film", "chrome", "metallic-silver", "pearl-rutile"};

TEST(MetalPresets, GoldFilmIsFiftyNanometresOfJohnsonAndChristyGoldOnGlass) {
  absl::StatusOr<proto::Material> m = Preset("gold-film");
  ASSERT_TRUE(m.ok()) << m.status();
  const proto::SamplingPlan plan = OnePlan(0.0, 16, 20);
  absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
  ASSERT_TRUE(t.ok()) << t.status();
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const proto::RefractiveIndex au = proto::LibraryIndex("Au")->index;
  double worst = 0.0;
  for (size_t b = 0; b < bins.size(); ++b) {
    const proto::OpticalConstant c = proto::EvaluateIndex(au, bins[b].center_nm);
    const std::vector<testing::Film> films = {{c.n, 50.0, c.k}};
    const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
    const double r = testing::SimpsonMean(
        lo, hi, 200, [&](double s) { return testing::ThinStackRT(1.0, 1.52, 0.0, films, s).R(); });
    const double tt = testing::SimpsonMean(
        lo, hi, 200, [&](double s) { return testing::ThinStackRT(1.0, 1.52, 0.0, films, s).T(); });
    EXPECT_NEAR(t->energy().reflected(int(b)), r, 1e-6) << "bin " << b;
    EXPECT_NEAR(t->energy().transmitted(int(b)), tt, 1e-6) << "bin " << b;
    worst = std::max({worst, std::abs(t->energy().reflected(int(b)) - r),
                      std::abs(t->energy().transmitted(int(b)) - tt)});
  }
  // Gold's colour: blue absorbed, red reflected.
  EXPECT_LT(t->energy().reflected(3), 0.45);   // 450 nm
  EXPECT_GT(t->energy().reflected(13), 0.88);  // 650 nm
  std::printf("gold-film: R(450) %.4f R(650) %.4f T(550) %.4f; worst |diff| to Rouard %.1e\n",
              t->energy().reflected(3), t->energy().reflected(13), t->energy().transmitted(8),
              worst);
}

TEST(MetalPresets, ChromeIsComplexFresnelOfChromium) {
  absl::StatusOr<proto::Material> m = Preset("chrome");
  ASSERT_TRUE(m.ok()) << m.status();
  const double theta = 30.0 * 3.14159265358979323846 / 180.0;
  const proto::SamplingPlan plan = OnePlan(30.0, 16, 20);
  absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
  ASSERT_TRUE(t.ok()) << t.status();
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const proto::RefractiveIndex cr = proto::LibraryIndex("Cr")->index;
  for (size_t b = 0; b < bins.size(); ++b) {
    const C n = proto::EvaluateIndex(cr, bins[b].center_nm).complex();
    const double ci = std::cos(theta), si = std::sin(theta);
    const C ct = std::sqrt(1.0 - si * si / (n * n));
    const double r =
        0.5 * (std::norm((ci - n * ct) / (ci + n * ct)) + std::norm((n * ci - ct) / (n * ci + ct)));
    EXPECT_NEAR(t->energy().reflected(int(b)), r, 1e-12) << "bin " << b;
  }
}

// Issue 28's Must show: metallic-silver closes its energy per bin within 1e-6, and has flop: at 45
// degrees of incidence, f at aspecular 15 (theta_o 30 on the mirror side) more than 5x f at
// aspecular 110 (theta_o 65 on the light's side), both averaged over the bins.
TEST(MetalPresets, MetallicSilverIsBrightClosesItsLedgerAndFlops) {
  absl::StatusOr<proto::Material> m = Preset("metallic-silver");
  ASSERT_TRUE(m.ok()) << m.status();
  const proto::SamplingPlan plan = OnePlan(45.0, 20000, 20);
  absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
  ASSERT_TRUE(t.ok()) << t.status();
  double worst = 0.0;
  for (double r : EnergyResidual(t->energy())) {
    EXPECT_NEAR(r, 0.0, 1e-6);
    worst = std::max(worst, std::abs(r));
  }
  // Aluminium reflects ~0.9 into the binder; flakes cover the tile several times over.
  EXPECT_GT(t->energy().reflected(8), 0.6);
  EXPECT_LT(t->energy().reflected(8), 0.95);
  absl::StatusOr<proto::BrdfSphere> sphere = SphereOf(*m, plan, *t);
  ASSERT_TRUE(sphere.ok()) << sphere.status();
  proto::Direction in;
  in.set_theta_deg(45);
  auto mean_f = [&](double theta, double phi) {
    proto::Direction out;
    out.set_theta_deg(theta);
    out.set_phi_deg(phi);
    absl::StatusOr<std::vector<double>> f = storage::EvaluateBrdf(*sphere, in, out);
    EXPECT_TRUE(f.ok() && !f->empty()) << f.status();
    double sum = 0.0;
    for (double v : f.value_or(std::vector<double>{})) sum += v;
    return f.ok() && !f->empty() ? sum / double(f->size()) : 0.0;
  };
  const double near = mean_f(30, 180), far = mean_f(65, 0);
  std::printf(
      "metallic-silver at 45: R(550) %.4f, worst ledger residual %.1e; f at aspecular 15 %.4f /sr, "
      "at aspecular 110 %.5f /sr (%.0fx)\n",
      t->energy().reflected(8), worst, near, far, near / far);
  EXPECT_GT(near, 5.0 * far);
}

// pearl-rutile's ledger closes per bin (its cost against the pearl's, the issue's "within 3x per
// ray", is tests/bench/optical_constants_bench, which the suite runs short).
TEST(MetalPresets, PearlRutileClosesItsLedger) {
  absl::StatusOr<proto::Material> rutile = Preset("pearl-rutile");
  ASSERT_TRUE(rutile.ok()) << rutile.status();
  absl::StatusOr<proto::CaptureTree> t = Trace(*rutile, OnePlan(0.0, 2000, 20));
  ASSERT_TRUE(t.ok()) << t.status();
  for (double r : EnergyResidual(t->energy())) EXPECT_NEAR(r, 0.0, 1e-5);
}

TEST(MetalPresets, PaperFigurePresetsKeepConstantIndices) {
  for (const std::string& name : client::ListPresets()) {
    if (std::find(std::begin(kMetalPresets), std::end(kMetalPresets), name) !=
        std::end(kMetalPresets)) {
      continue;
    }
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name;
    EXPECT_FALSE(worker::HasPerBinOptics(*m)) << name;
    EXPECT_FALSE(m->has_ambient_refractive_index()) << name;
    EXPECT_FALSE(m->backing().has_refractive_index()) << name;
    for (const proto::Layer& l : m->layers()) {
      EXPECT_FALSE(
          l.has_refractive_index() || l.has_flakes() || l.spheres().has_refractive_index() ||
          l.platelets().has_coating_refractive_index() || l.platelets().has_mica_refractive_index())
          << name;
    }
  }
  for (const char* name : kMetalPresets) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    EXPECT_TRUE(worker::HasPerBinOptics(*m)) << name;
  }
}

}  // namespace
}  // namespace gonio::paints
