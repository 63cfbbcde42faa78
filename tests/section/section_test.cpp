// client/section (issue 30, item 4): the cross-section draws the inclusions where the worker
// places them. The positions come from the worker's placement (gonio/worker/microstructure.h),
// the pixels from the decoded PNG, and the picture mapping from the Layout's numbers by the
// formula section.h documents -- not from the drawing code -- so a drawing that is offset,
// mirrored or scaled differently fails. Also: the rough top's profile, the SVG, bad options.
#include "section.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <pugixml.hpp>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/proto/material_io.h"
#include "gonio/worker/microstructure.h"
#include "image_util.h"

namespace gonio {
namespace {

using client::section::Colour;
using client::section::Layout;
using client::section::Options;

proto::Material Preset(const std::string& name) {
  absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/" + name + ".textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : proto::Material();
}

struct Pixel {
  double r, g, b;
};
Pixel At(const testing::RgbImage& img, double px, double py) {
  const int i = int(std::floor(px)), j = int(std::floor(py));
  const unsigned char* p = &img.rgb[3 * (size_t(j) * img.width + i)];
  return {p[0] / 255.0, p[1] / 255.0, p[2] / 255.0};
}
double Distance(const Pixel& p, const Colour& c) {
  return std::max({std::abs(p.r - c.r), std::abs(p.g - c.g), std::abs(p.b - c.b)});
}

// The documented mapping (section.h, Layout).
double Px(const Layout& L, double x) { return L.section_x + (x - L.x0_um) * L.scale; }
double Py(const Layout& L, double z) { return L.section_y + (L.z_top_um - z) * L.scale; }

// Local coordinates of world point w in platelet q's frame.
Vec3 Local(const worker::PlacedPlatelet& q, const Vec3& w) {
  const Vec3 d = w - q.center;
  return {Dot(d, q.u), Dot(d, q.v), Dot(d, q.n)};
}

// Points of the cut plane y = L.cut_y_um on the platelets' mid-planes (half way through their
// thickness), at least `inset` um inside their square, inside the window and 3 px clear of the
// top and bottom boundaries.
std::vector<Vec3> MidPlanePoints(const worker::Microstructure& g, const Layout& L, double inset) {
  std::vector<Vec3> out;
  const double y0 = L.cut_y_um, clear = 3 / L.scale;
  for (const worker::PlacedPlatelet& q : g.platelets()) {
    const double zm = 0.5 * (q.z[0] + q.z[3]);
    for (double x = L.x0_um + clear; x < L.x0_um + L.span_um - clear; x += 0.25) {
      // (x, y0, z) with n . ((x, y0, z) - c) = zm.
      const double z =
          q.center.z + (zm - q.n.x * (x - q.center.x) - q.n.y * (y0 - q.center.y)) / q.n.z;
      const Vec3 l = Local(q, Vec3(x, y0, z));
      if (std::abs(l.x) > q.half_width - inset || std::abs(l.y) > q.half_width - inset) continue;
      bool near_boundary = false;
      for (int k = 0; k < g.boundary_count(); ++k) {
        near_boundary |= std::abs(z - g.BoundaryZ(k, x, y0)) < clear;
      }
      if (!near_boundary) out.push_back(Vec3(x, y0, z));
    }
  }
  return out;
}

// True when (x, y0, z) is more than `margin` um from every platelet's box.
bool ClearOfPlatelets(const worker::Microstructure& g, const Vec3& w, double margin) {
  for (const worker::PlacedPlatelet& q : g.platelets()) {
    const Vec3 l = Local(q, w);
    if (std::abs(l.x) <= q.half_width + margin && std::abs(l.y) <= q.half_width + margin &&
        l.z >= q.z[0] - margin && l.z <= q.z[3] + margin) {
      return false;
    }
  }
  return true;
}

// Draws `name`, then reads the picture at the mid-planes of the inclusions the worker placed
// (they must show `inclusion`) and at matrix points clear of them (they must show the layer's
// colour).
void CheckInclusions(const std::string& name, int layer, const Colour& inclusion) {
  const proto::Material m = Preset(name);
  Options o;
  o.width_px = 3000;  // 25 px per um for the pearl: a 0.12-0.41 um platelet is 3-10 px thick
  testing::TempDir dir;
  const std::string png = dir.File(name + ".png");
  ASSERT_TRUE(client::section::Draw(m, o, png).ok());
  absl::StatusOr<Layout> L = client::section::ComputeLayout(m, o);
  ASSERT_TRUE(L.ok()) << L.status();
  absl::StatusOr<worker::Microstructure> g = worker::Microstructure::Build(m);
  ASSERT_TRUE(g.ok()) << g.status();
  const testing::RgbImage img = testing::ReadPng(png);
  ASSERT_TRUE(img.error.empty()) << img.error;
  ASSERT_EQ(img.width, L->width);
  ASSERT_EQ(img.height, L->height);

  const std::vector<Vec3> on = MidPlanePoints(*g, *L, 0.5);
  int hits = 0;
  for (const Vec3& w : on) {
    const Pixel p = At(img, Px(*L, w.x), Py(*L, w.z));
    if (Distance(p, inclusion) < 0.03) {
      ++hits;
    } else if (on.size() - hits < 5) {
      ADD_FAILURE() << name << ": no inclusion drawn at x " << w.x << " z " << w.z << " um (px "
                    << Px(*L, w.x) << ", " << Py(*L, w.z) << "): rgb " << p.r << " " << p.g << " "
                    << p.b;
    }
  }
  // Matrix points of the layer clear of every inclusion by 4 px.
  const Colour matrix = client::section::LayerColour(m, layer);
  const double top = g->BoundaryMeanZ(layer), bottom = g->BoundaryMeanZ(layer + 1);
  int clear = 0, matrix_ok = 0;
  for (double x = L->x0_um + 1; x < L->x0_um + L->span_um - 1; x += L->span_um / 97) {
    for (double z = bottom + 0.3; z < top - 0.3; z += (top - bottom) / 23) {
      const Vec3 w(x, L->cut_y_um, z);
      if (!ClearOfPlatelets(*g, w, 4 / L->scale)) continue;
      ++clear;
      if (Distance(At(img, Px(*L, x), Py(*L, z)), matrix) < 0.03) ++matrix_ok;
    }
  }
  std::printf(
      "%s: %zu mid-plane points of %zu placed platelets/flakes, %d show the inclusion's "
      "colour; %d of %d matrix points show the matrix's\n",
      name.c_str(), on.size(), g->platelets().size(), hits, matrix_ok, clear);
  EXPECT_GE(on.size(), 40u) << "too few inclusions cut to test";
  EXPECT_EQ(hits, int(on.size()));
  EXPECT_GE(clear, 200);
  EXPECT_EQ(matrix_ok, clear);
}

TEST(Section, PearlPlateletsWhereTheWorkerPutsThem) {
  CheckInclusions("pearl", 0, client::section::kPlateletColour);
}

TEST(Section, MetallicSilverFlakesWhereTheWorkerPutsThem) {
  CheckInclusions("metallic-silver", 1, client::section::kFlakeColour);
}

// The rough top is drawn where the worker's height field is: just above it the ambient, just
// below it the layer.
TEST(Section, RoughTopFollowsTheHeightField) {
  const proto::Material m = Preset("rough-interface-3");
  Options o;
  o.span_um = 200;  // 5 px per um: the rms 3 um top spans ~30 px
  o.depth_um = 60;
  testing::TempDir dir;
  const std::string png = dir.File("rough.png");
  ASSERT_TRUE(client::section::Draw(m, o, png).ok());
  absl::StatusOr<Layout> L = client::section::ComputeLayout(m, o);
  ASSERT_TRUE(L.ok()) << L.status();
  absl::StatusOr<worker::Microstructure> g = worker::Microstructure::Build(m);
  ASSERT_TRUE(g.ok()) << g.status();
  ASSERT_TRUE(g->BoundaryRough(0));
  const testing::RgbImage img = testing::ReadPng(png);
  ASSERT_TRUE(img.error.empty()) << img.error;
  const Colour layer = client::section::LayerColour(m, 0);
  int n = 0, ok = 0;
  double lo = 1e9, hi = -1e9;
  for (double px = L->section_x + 3; px < L->section_x + L->section_w - 3; px += 5) {
    const double x = L->x0_um + (px + 0.5 - L->section_x) / L->scale;
    const double z = g->BoundaryZ(0, x, L->cut_y_um);
    lo = std::min(lo, z), hi = std::max(hi, z);
    // The profile's steepness over +-1 px in x moves it; look 4 px clear of its extremes there.
    double zmin = z, zmax = z;
    for (double dx = -1.5; dx <= 1.5; dx += 0.25) {
      const double zz = g->BoundaryZ(0, x + dx / L->scale, L->cut_y_um);
      zmin = std::min(zmin, zz), zmax = std::max(zmax, zz);
    }
    const Pixel above = At(img, px, Py(*L, zmax) - 4);
    const Pixel below = At(img, px, Py(*L, zmin) + 4);
    ++n;
    if (Distance(above, client::section::kAmbientColour) < 0.03 && Distance(below, layer) < 0.03) {
      ++ok;
    }
  }
  std::printf(
      "rough-interface-3: the top ranges over %.2f..%.2f um along the cut; %d of %d "
      "columns show ambient above it and the layer below\n",
      lo, hi, ok, n);
  EXPECT_GT(hi - lo, 4.0);  // rms 3 um: the profile is visibly rough
  EXPECT_EQ(ok, n);
}

TEST(Section, SvgParses) {
  testing::TempDir dir;
  const std::string svg = dir.File("pearl.svg");
  ASSERT_TRUE(client::section::Draw(Preset("pearl"), Options(), svg).ok());
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_file(svg.c_str()));
  EXPECT_STREQ(doc.document_element().name(), "svg");
}

TEST(Section, BadOptionsNameTheField) {
  const proto::Material m = Preset("pearl");
  testing::TempDir dir;
  Options o;
  o.cut_y_um = 401;
  absl::Status s = client::section::Draw(m, o, dir.File("a.png"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--y-um"), std::string::npos) << s;
  o = Options();
  o.x0_um = 350;
  o.span_um = 100;
  s = client::section::Draw(m, o, dir.File("a.png"));
  EXPECT_NE(s.message().find("--x-um/--span-um"), std::string::npos) << s;
  s = client::section::Draw(m, Options(), dir.File("a.jpg"));
  EXPECT_NE(s.message().find("must end in .png or .svg"), std::string::npos) << s;
  proto::Material bad = m;
  bad.mutable_layers(0)->set_thickness_um(-1);
  s = client::section::Draw(bad, Options(), dir.File("a.png"));
  EXPECT_NE(s.message().find("layers[0].thickness_um"), std::string::npos) << s;
}

// Through the CLI: a preset name, a missing one.
TEST(SectionCli, PresetAndBadName) {
  testing::TempDir dir;
  const testing::CommandResult ok =
      testing::Gonio({"section", "pearl", "-o", "pearl.png", "--quiet"}, dir.path());
  ASSERT_EQ(ok.exit_code, 0) << ok.Describe();
  const testing::RgbImage img = testing::ReadPng(dir.File("pearl.png"));
  EXPECT_TRUE(img.error.empty()) << img.error;
  EXPECT_GT(img.width, 1000);
  // A material file: spheres under a rough top, the SVG.
  dir.Write("paint.textproto", R"(name: "test-paint"
tile_width_um: 200
layers {
  name: "binder" index: 1.5 thickness_um: 40
  top { gaussian { rms_height_um: 1 correlation_length_um: 10 seed: 7 } }
  spheres { diameter_um: 6 index: 2.0 count: 300 seed: 3 }
}
backing { kind: LAMBERTIAN reflectance { wavelength_nm: 380 value: 0.8 } }
)");
  const testing::CommandResult file = testing::Gonio(
      {"section", "paint.textproto", "-o", "paint.svg", "--span-um", "100"}, dir.path());
  ASSERT_EQ(file.exit_code, 0) << file.Describe();
  pugi::xml_document doc;
  EXPECT_TRUE(doc.load_file(dir.File("paint.svg").c_str()));
  const testing::CommandResult bad =
      testing::Gonio({"section", "no-such-paint", "-o", "x.png"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_NE(bad.err.find("no-such-paint"), std::string::npos) << bad.Describe();
}

}  // namespace
}  // namespace gonio
