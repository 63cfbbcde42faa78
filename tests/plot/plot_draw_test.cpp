// The drawing of client/plot without the CLI: known data (an ideal Lambertian reflector of
// albedo 0.6, f = 0.6/pi everywhere) drawn to PNG and SVG. In the PNG the polar slice must be a
// semicircle of radius R f / r_max about the surface point -- ink there, background between the
// rings inside it -- and the map disc must carry the cells' colour; the SVG must parse as XML
// with the drawing's elements. Bad sizes and extensions are refused by name.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <pugixml.hpp>
#include <string>

#include "cli_process.h"
#include "image_util.h"
#include "plot.h"

namespace gonio::client::plot {
namespace {

using ::testing::HasSubstr;

constexpr double kF = 0.6 / kPi;

PlotData Lambertian() {
  PlotData d;
  d.material = "ideal-lambertian-0.6";
  d.description = "an ideal diffuse reflector of albedo 0.6 (known data, not a simulation)";
  d.plan = "test data";
  d.theta_deg = 30;
  for (int b = 0; b < 20; ++b) d.wavelength_nm.push_back(390 + 20 * b);
  d.curve_bins = {2, 6, 10, 14, 18};
  for (int a = -89; a <= 89; ++a) {
    SlicePoint p;
    p.angle_deg = a;
    p.theta_deg = std::abs(a);
    p.phi_deg = a >= 0 ? 180 : 0;
    p.value.assign(20, kF);
    p.luminance = kF;
    p.colour = {1, 1, 1};
    d.slice.push_back(p);
  }
  d.reflectance.assign(20, 0.6);
  d.reflectance_sigma.assign(20, 0.01);
  d.transmittance.assign(20, 0.0);
  d.transmittance_sigma.assign(20, 0.0);
  d.has_variance = true;
  d.albedo_colour = {0.8, 0.8, 0.8};
  d.map_grid = 32;
  d.map_scale = 1 / kF;
  for (int j = 0; j < 32; ++j) {
    for (int i = 0; i < 32; ++i) {
      const double u = (i + 0.5) / 16 - 1, v = 1 - (j + 0.5) / 16;
      if (std::hypot(u, v) >= 1) continue;
      MapCell c;
      c.i = i, c.j = j;
      c.theta_deg = 90 * std::hypot(u, v);
      c.value.assign(20, kF);
      c.luminance = kF;
      c.colour = {0.2, 0.6, 0.4};  // distinct from anything else drawn
      d.map.push_back(c);
    }
  }
  return d;
}

class PlotDraw : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(PlotDraw, PngHasTheSemicircleWhereLambertSaysAndBackgroundElsewhere) {
  const auto [w, h] = GetParam();
  gonio::testing::TempDir dir;
  const PlotData d = Lambertian();
  const std::string path = dir.File("lambert.png");
  ASSERT_TRUE(DrawPlot(d, w, h, path).ok());
  const gonio::testing::RgbImage img = gonio::testing::ReadPng(path);
  ASSERT_TRUE(img.ok()) << img.error;
  EXPECT_EQ(img.width, w);
  EXPECT_EQ(img.height, h);

  const PlotLayout L = ComputeLayout(d, w, h);
  const PolarAxes& A = L.polar;
  EXPECT_NEAR(A.r_max, 0.2, 1e-12);  // 0.191 rounds up to the ring at 0.2
  EXPECT_FALSE(A.full_circle);
  ASSERT_GT(A.radius, 100);
  const double r = A.radius * kF / A.r_max;
  int inked = 0, tried = 0;
  for (int a = -85; a <= 85; a += 5) {
    const double t = a * kPi / 180;
    // On the arc: the luminance curve's dark casing is within a few pixels of every point.
    ++tried;
    if (img.InkNear(A.cx + r * std::sin(t), A.cy - r * std::cos(t), 3) > 120) ++inked;
  }
  EXPECT_EQ(inked, tried) << "the semicircle of radius " << r << " px about (" << A.cx << ", "
                          << A.cy << ")";
  // Inside it, between the rings (0.05, 0.1, ...) and away from the spokes (every 30 degrees)
  // and the mirror direction (30): white.
  for (double f : {0.075, 0.125}) {
    for (int a : {-75, -45, -15, 45, 75}) {
      const double t = a * kPi / 180, rr = A.radius * f / A.r_max;
      const int x = int(std::lround(A.cx + rr * std::sin(t)));
      const int y = int(std::lround(A.cy - rr * std::cos(t)));
      EXPECT_EQ(img.Ink(x, y), 0) << "at f " << f << ", angle " << a << ": (" << x << ", " << y
                                  << ")";
    }
  }
  // Just outside the arc (a tenth of the radius), where no curve goes: no ink at 20-60 degrees.
  for (int a : {-50, -40, 40, 50}) {
    const double t = a * kPi / 180, rr = r + 0.5 * (A.radius - r);
    if (A.radius - r < 6) break;
    EXPECT_LT(img.Ink(int(std::lround(A.cx + rr * std::sin(t))),
                      int(std::lround(A.cy - rr * std::cos(t)))),
              40)
        << a;
  }
  // The map: the cells' colour inside the disc, white outside it.
  const uint8_t* c =
      img.At(int(L.map_cx + 0.35 * L.map_radius), int(L.map_cy + 0.2 * L.map_radius));
  EXPECT_NEAR(c[0], 51, 2);
  EXPECT_NEAR(c[1], 153, 2);
  EXPECT_NEAR(c[2], 102, 2);
  EXPECT_EQ(img.Ink(int(L.map_cx + 0.75 * L.map_radius), int(L.map_cy - 0.95 * L.map_radius)), 0);
}

INSTANTIATE_TEST_SUITE_P(Sizes, PlotDraw,
                         ::testing::Values(std::make_pair(1200, 800), std::make_pair(900, 560),
                                           std::make_pair(1600, 1200)));

TEST(PlotDrawSvg, ParsesAsXmlWithPathsTextAndTheMapImage) {
  gonio::testing::TempDir dir;
  const std::string path = dir.File("lambert.SVG");
  ASSERT_TRUE(DrawPlot(Lambertian(), 1000, 700, path).ok());
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_file(path.c_str());
  ASSERT_TRUE(parsed) << parsed.description() << " at offset " << parsed.offset;
  const pugi::xml_node svg = doc.child("svg");
  ASSERT_TRUE(svg);
  EXPECT_EQ(std::string(svg.attribute("width").value()), "1000pt");
  EXPECT_EQ(std::string(svg.attribute("height").value()), "700pt");
  // Curves, axes and glyph outlines are paths; text is glyph symbols placed by <use>; the map
  // is one embedded raster.
  EXPECT_GT(doc.select_nodes("//*[local-name()='path']").size(), 50u);
  EXPECT_GT(doc.select_nodes("//*[local-name()='use']").size(), 100u);
  EXPECT_EQ(doc.select_nodes("//*[local-name()='image']").size(), 1u);
}

TEST(PlotDrawErrors, BadSizeAndExtensionAreNamed) {
  gonio::testing::TempDir dir;
  const absl::Status zero = DrawPlot(Lambertian(), 0, 800, dir.File("a.png"));
  EXPECT_EQ(zero.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(zero.message(), HasSubstr("0x800"));
  const absl::Status jpg = DrawPlot(Lambertian(), 100, 100, dir.File("a.jpg"));
  EXPECT_EQ(jpg.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(jpg.message(), HasSubstr("'.jpg'"));
  const absl::Status none = DrawPlot(Lambertian(), 100, 100, dir.File("a"));
  EXPECT_THAT(none.message(), HasSubstr("no extension"));
  const absl::Status unwritable = DrawPlot(Lambertian(), 100, 100, dir.File("no/such/a.png"));
  EXPECT_EQ(unwritable.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(unwritable.message(), HasSubstr("no/such/a.png"));
}

TEST(PlotLayout, LogRadiusIsDecades) {
  PolarAxes a;
  a.radius = 400, a.log_scale = true, a.r_max = 10, a.r_min = 1e-3;
  EXPECT_DOUBLE_EQ(PolarRadius(a, 10), 400);
  EXPECT_DOUBLE_EQ(PolarRadius(a, 1), 300);
  EXPECT_DOUBLE_EQ(PolarRadius(a, 1e-3), 0);
  EXPECT_DOUBLE_EQ(PolarRadius(a, 0), 0);
  double x, y;
  PolarPoint(a, 90, 1, &x, &y);  // along the surface, mirror side: to the right
  EXPECT_NEAR(x, 300, 1e-9);
  EXPECT_NEAR(y, 0, 1e-9);
}

// The map's colour bar is drawn in the map's mean chromaticity (PlotData::bar_colour), so its
// pixel at fraction t is the encoded t * bar_colour -- a grey bar fails.
TEST(PlotDrawBar, ColourBarIsInTheMapsColours) {
  for (const auto& [w, h] : {std::make_pair(1200, 800), std::make_pair(900, 1400)}) {
    gonio::testing::TempDir dir;
    PlotData d = Lambertian();
    d.bar_colour = {0.15, 0.45, 1.0};
    d.bar_max_luminance = 0.12;
    const std::string path = dir.File("bar.png");
    ASSERT_TRUE(DrawPlot(d, w, h, path).ok());
    const gonio::testing::RgbImage img = gonio::testing::ReadPng(path);
    ASSERT_TRUE(img.ok()) << img.error;
    const PlotLayout L = ComputeLayout(d, w, h);
    const Rect& B = L.map_bar;
    ASSERT_GT(B.w, 5);
    ASSERT_GT(B.h, 5);
    for (double t : {0.2, 0.5, 0.8}) {
      const double x = L.map_bar_below ? B.x + t * B.w : B.x + 0.5 * B.w;
      const double y = L.map_bar_below ? B.y + 0.5 * B.h : B.y + (1 - t) * B.h;
      const uint8_t* px = img.At(int(x), int(y));
      const double want[3] = {SrgbEncode(t * 0.15), SrgbEncode(t * 0.45), SrgbEncode(t * 1.0)};
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(px[c] / 255.0, want[c], 0.03)
            << w << "x" << h << (L.map_bar_below ? " bar below" : " bar right") << ", t " << t
            << ", channel " << c;
      }
    }
  }
}

// A spike (PlotData::spike) is left out of the radius's scale and of the curves, and drawn as a
// marker at the rim on its angle.
TEST(PlotDrawSpike, SpikeIsAMarkerAndTheLobeKeepsTheScale) {
  gonio::testing::TempDir dir;
  PlotData d = Lambertian();
  for (SlicePoint& p : d.slice) {
    if (p.angle_deg == 30) {
      p.value.assign(20, 3.7e4);
      p.luminance = 3.7e4;
      p.spike = true;
    } else {  // a lobe of 0.13 /sr: its curve at 0.87 of the radius, clear of the marker
      p.value.assign(20, 0.13);
      p.luminance = 0.13;
    }
  }
  d.spike = true;
  d.spike_angle_deg = 30;
  d.spike_luminance = 3.7e4;
  d.spike_max_value = 3.7e4;
  const PlotLayout L = ComputeLayout(d, 1200, 800);
  EXPECT_NEAR(L.polar.r_max, 0.15, 1e-12);  // the lobe's scale, not the spike's
  const std::string path = dir.File("spike.png");
  ASSERT_TRUE(DrawPlot(d, 1200, 800, path).ok());
  const gonio::testing::RgbImage img = gonio::testing::ReadPng(path);
  ASSERT_TRUE(img.ok()) << img.error;
  // The marker: dark ink just inside the rim on the 30 degree direction.
  const PolarAxes& A = L.polar;
  const double t = 30 * kPi / 180, r = A.radius - 10;
  EXPECT_GT(img.InkNear(A.cx + r * std::sin(t), A.cy - r * std::cos(t), 1), 200);
  // Unmarked, the spike point clipped to the rim would flatten the lobe; marked, the lobe's
  // semicircle is still at its own radius.
  d.spike = false;
  for (SlicePoint& p : d.slice) p.spike = false;
  EXPECT_GT(ComputeLayout(d, 1200, 800).polar.r_max, 1e4);
}

TEST(PlotLayout, LogFloorFromTheData) {
  PlotData d = Lambertian();
  d.log_scale = true;
  EXPECT_NEAR(ComputeLayout(d, 1200, 800).polar.r_min, 1e-4, 1e-16);  // hand-made: 4 decades
  d.log_floor = 1e-6;
  EXPECT_NEAR(ComputeLayout(d, 1200, 800).polar.r_min, 1e-6, 1e-18);
}

}  // namespace
}  // namespace gonio::client::plot
