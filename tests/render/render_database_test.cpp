// The renderer on databases computed by the real tracer: the three estimators agree on a glossy
// paint, and the eight thin films of the paper's Figure 9 have their closed-form colours.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>

#include "../storage/traced.h"
#include "colour.h"
#include "gonio/render/renderer.h"
#include "gonio/render/scenes.h"
#include "render_test_util.h"

namespace gonio::render {
namespace {

std::shared_ptr<const Bsdf> Traced(const proto::Material& m, const proto::SamplingPlan& plan) {
  storage::BrdfDatabase db = testing::TraceJob(m, plan);
  return testing::DatabaseMaterial(db.sphere);
}

Scene SphereUnderWindow(std::shared_ptr<const Bsdf> material,
                        const std::vector<proto::WavelengthBin>& bins) {
  Scene s;
  s.bins = bins;
  s.materials = {std::move(material)};
  Object o;
  o.centre = {0, 0, 0};
  o.radius = 1;
  s.objects = {o};
  s.camera = {{0, -5, 0}, {0, 0, 0}, {0, 0, 1}, 28};
  // A large window to the side (not between the camera and the sphere), so that cell sampling
  // alone reaches it often enough to be compared.
  s.lights = WindowLight({-2.6, -2.0, 2.0}, {0, 0, 0}, 3.0, 3.0, 0.2,
                         std::vector<double>(bins.size(), 1.0));
  NormaliseLights(&s.lights, {0, 0, 0});
  return s;
}

// Light sampling only, BSDF (cell) sampling only and MIS estimate the same integral; on a
// convex object under area lights they must agree within noise. Blocks of the image are
// compared by a z-test on their mean Y with the standard errors of the pixels' own samples.
TEST(Estimators, LightOnlyBsdfOnlyAndMisAgreeOnGlossyPaint) {
  const proto::Material paint = testing::Preset("paint-rough-3");
  const proto::SamplingPlan plan = testing::MakePlan({0, 20, 40, 60, 80}, 2000, 8);
  std::shared_ptr<const Bsdf> m = Traced(paint, plan);
  const auto* db = dynamic_cast<const DatabaseBsdf*>(m.get());
  ASSERT_NE(db, nullptr);
  const Scene s = SphereUnderWindow(m, BinsOf(db->query()));
  RenderOptions o;
  o.width = 16, o.height = 16, o.spp = 16, o.seed = 5;
  o.max_depth = 1;  // direct light only: the three estimators differ there and only there
  std::vector<RenderedImage> img;
  for (Strategy st : {Strategy::kMis, Strategy::kLightOnly, Strategy::kBsdfOnly}) {
    o.strategy = st;
    // Cell sampling alone finds the window on few paths: give it more of them.
    o.spp = st == Strategy::kBsdfOnly ? 96 : 16;
    absl::StatusOr<RenderedImage> r = Render(s, o);
    ASSERT_TRUE(r.ok()) << r.status();
    img.push_back(*std::move(r));
  }
  const char* names[3] = {"MIS", "light only", "BSDF only"};
  double worst = 0, peak = 0;
  for (int by = 0; by < 2; ++by) {
    for (int bx = 0; bx < 2; ++bx) {
      peak = std::max(peak, testing::Region(img[0], 8 * bx, 8 * by, 8 * bx + 8, 8 * by + 8).mean);
    }
  }
  int blocks = 0;
  for (int by = 0; by < 2; ++by) {
    for (int bx = 0; bx < 2; ++bx) {
      testing::RegionMean r[3];
      for (int k = 0; k < 3; ++k) {
        r[k] = testing::Region(img[k], 8 * bx, 8 * by, 8 * bx + 8, 8 * by + 8);
      }
      if (r[0].mean < 0.05 * peak) continue;  // background or barely lit
      ++blocks;
      for (int k = 1; k < 3; ++k) {
        ASSERT_GT(r[k].se, 0) << names[k] << " found no light in block " << bx << "," << by;
        const double z = (r[k].mean - r[0].mean) / std::hypot(r[k].se, r[0].se);
        worst = std::max(worst, std::abs(z));
        std::printf("block (%d,%d): %s %.4f +- %.4f, %s %.4f +- %.4f, z %.2f\n", bx, by, names[0],
                    r[0].mean, r[0].se, names[k], r[k].mean, r[k].se, z);
        // 4 sigma: a false alarm rate below 1e-3 over the 8 comparisons.
        EXPECT_LT(std::abs(z), 4.0) << names[k] << " vs MIS in block " << bx << "," << by;
      }
    }
  }
  std::printf("estimators: %d lit blocks, worst |z| %.2f\n", blocks, worst);
  EXPECT_GE(blocks, 3);
}

// Airy reflectance of a film of index 2.3 in air at normal incidence (Born and Wolf 1.6.4), as
// tests/client/figure10_test.cpp has it, averaged over a bin uniformly in wavenumber.
double FilmReflectance(double ot_nm, double sigma) {
  const double n = 2.3, r01 = (1 - n) / (1 + n), r12 = -r01;
  const std::complex<double> phase = std::polar(1.0, 2.0 * (2 * kPi * ot_nm * sigma));
  return std::norm((r01 + r12 * phase) / (1.0 + r01 * r12 * phase));
}
double BinAverage(double ot_nm, double lo, double hi) {
  constexpr int kN = 2000;
  const double a = 1 / hi, b = 1 / lo, h = (b - a) / kN;
  double sum = FilmReflectance(ot_nm, a) + FilmReflectance(ot_nm, b);
  for (int k = 1; k < kN; ++k) sum += (k % 2 ? 4 : 2) * FilmReflectance(ot_nm, a + k * h);
  return sum * h / 3 / (b - a);
}

// Figure 9: each film's sphere seen at its centre (normal view) with the light behind the
// camera shows the film's normal-incidence reflectance times the light: its CIELAB colour must
// match the closed form's (bins as the database's) within Delta E*ab 3. The paper's third column
// (310.5 and 586.5 nm, Figure 10's blue films) must come out blue.
TEST(Figure9, FilmSpheresHaveTheClosedFormColoursAtNormalView) {
  const char* films[8] = {"218.5", "264.5", "310.5", "345.0", "448.5", "517.5", "586.5", "667.0"};
  const proto::SamplingPlan plan = testing::MakePlan({0, 15}, 64, 20);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  std::vector<double> ones(bins.size(), 1.0);
  const client::Xyz white = *client::ReflectanceToXyz(bins, ones);
  double hue[8];
  for (int i = 0; i < 8; ++i) {
    const double ot = std::stod(films[i]);
    Scene s;
    s.bins = bins;
    s.materials = {Traced(testing::Preset(std::string("thin-film-") + films[i]), plan)};
    Object o;
    o.centre = {0, 0, 0};
    o.radius = 1;
    s.objects = {o};
    s.camera = {{0, -6, 0}, {0, 0, 0}, {0, 0, 1}, 1.0};
    RectLight l;  // behind the camera, facing the sphere, D65 white of luminance 1
    l.corner = {-6, -7, -6};
    l.u = {0, 0, 12};
    l.v = {12, 0, 0};
    l.radiance = ones;
    ASSERT_GT(Cross(l.u, l.v).y, 0);
    s.lights = {l};
    RenderOptions opt;
    opt.width = 4, opt.height = 4, opt.spp = 4, opt.seed = 1;
    absl::StatusOr<RenderedImage> img = Render(s, opt);
    ASSERT_TRUE(img.ok()) << img.status();
    client::Xyz xyz;
    for (int p = 0; p < 16; ++p) {
      xyz.x += img->xyz[3 * p] * 100 / 16;
      xyz.y += img->xyz[3 * p + 1] * 100 / 16;
      xyz.z += img->xyz[3 * p + 2] * 100 / 16;
    }
    const client::Lab got = client::XyzToLab(xyz, white);
    std::vector<double> r;
    for (const proto::WavelengthBin& b : bins) r.push_back(BinAverage(ot, b.lo_nm, b.hi_nm));
    const client::Lab want = *client::ReflectanceToLab(bins, r);
    const double de =
        std::sqrt((got.l - want.l) * (got.l - want.l) + (got.a - want.a) * (got.a - want.a) +
                  (got.b - want.b) * (got.b - want.b));
    hue[i] = std::fmod(Degrees(std::atan2(got.b, got.a)) + 360, 360);
    const double want_hue = std::fmod(Degrees(std::atan2(want.b, want.a)) + 360, 360);
    std::printf(
        "film %s nm: rendered L*a*b* (%.2f, %.2f, %.2f) h %.1f, closed form (%.2f, %.2f, "
        "%.2f) h %.1f, Delta E*ab %.3f\n",
        films[i], got.l, got.a, got.b, hue[i], want.l, want.a, want.b, want_hue, de);
    EXPECT_LT(de, 3.0) << films[i];
  }
  // The paper's hue order along each row (Figure 9: two orders of interference colours):
  // yellow, then magenta, then blue (Figure 10's films), then on towards green, i.e. the hue
  // angle falls from the second column to the fourth.
  for (int row = 0; row < 2; ++row) {
    const double* h = hue + 4 * row;
    EXPECT_GT(h[0], 60) << "first column is yellow (row " << row << ")";
    EXPECT_LT(h[0], 110) << "first column is yellow (row " << row << ")";
    EXPECT_GT(h[1], 300) << "second column is magenta (row " << row << ")";
    EXPECT_GT(h[2], 240) << "third column is blue (row " << row << ")";
    EXPECT_LT(h[2], 280) << "third column is blue (row " << row << ")";
    EXPECT_GT(h[1], h[2]) << "row " << row;
    EXPECT_GT(h[2], h[3]) << "row " << row;
    EXPECT_GT(h[3], 120) << "fourth column is between green and cyan (row " << row << ")";
  }
}

}  // namespace
}  // namespace gonio::render
