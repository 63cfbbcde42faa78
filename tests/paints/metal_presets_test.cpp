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

TEST(MetalPresets, MetallicSilverIsBrightAndClosesItsLedger) {
  absl::StatusOr<proto::Material> m = Preset("metallic-silver");
  ASSERT_TRUE(m.ok()) << m.status();
  const proto::SamplingPlan plan = OnePlan(45.0, 2000, 20);
  absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
  ASSERT_TRUE(t.ok()) << t.status();
  for (double r : EnergyResidual(t->energy())) EXPECT_NEAR(r, 0.0, 1e-12);
  // Aluminium reflects ~0.9 into the binder; flakes cover the tile several times over.
  EXPECT_GT(t->energy().reflected(8), 0.6);
  EXPECT_LT(t->energy().reflected(8), 0.95);
  std::printf("metallic-silver at 45: R(550) %.4f\n", t->energy().reflected(8));
}

// Issue 28: "pearl-rutile within 3x pearl per ray" -- the per-bin films of its face hits cost a
// Prepare per bin where the pearl's are prepared once per hit.
TEST(MetalPresets, PearlRutileCostsLessThanThreeTimesThePearlPerRay) {
  absl::StatusOr<proto::Material> pearl = Preset("pearl"), rutile = Preset("pearl-rutile");
  ASSERT_TRUE(pearl.ok() && rutile.ok());
  const proto::SamplingPlan plan = OnePlan(0.0, 2000, 20);
  auto seconds = [&](const proto::Material& m) {
    const double start = Now();
    absl::StatusOr<proto::CaptureTree> t = Trace(m, plan, 1);
    EXPECT_TRUE(t.ok()) << t.status();
    if (t.ok()) {
      for (double r : EnergyResidual(t->energy())) EXPECT_NEAR(r, 0.0, 1e-5);
    }
    return SecondsSince(start);
  };
  seconds(*pearl);  // warm the geometry cache and the allocator
  const double a = seconds(*pearl), b = seconds(*rutile);
  std::printf("2000 rays, one thread: pearl %.2f s, pearl-rutile %.2f s (%.2fx)\n", a, b, b / a);
  EXPECT_LT(b, 3.0 * a);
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
