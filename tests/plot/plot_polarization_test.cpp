// `gonio plot --polarization` (issue 32 item 3): the degree and angle of linear polarization for
// unpolarized light over the hemisphere, drawn beside the power map, through the real binaries
// (gonio run --polarimetric, then gonio plot --json) and read back from the PNG.
//  - Smooth black dielectric (n 1.5): at the mirror direction DoLP = |Rs - Rp| / (Rs + Rp)
//    (Fresnel), 1 at Brewster (56.31 degrees), and the reflection is s-polarized (AoP 0).
//  - Rough dielectric (rough-interface-1.5: Beckmann alpha 0.15, n 1.3): the lobe is
//    s-polarized, each direction along the s of the facet plane holding wi and wo; at the
//    specular direction DoLP is near the facet's Fresnel value at theta_i.
//  - A Lambertian reflector: DoLP 0 (a pure depolarizer).
//  - A plain database: a clear error naming --polarimetric.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_process.h"
#include "image_util.h"

namespace gonio {
namespace {

using testing::Gonio;
using testing::TempDir;

constexpr double kPi = 3.14159265358979323846;

double FresnelDolp(double theta_deg, double n) {
  const double t = theta_deg * kPi / 180, ci = std::cos(t), st = std::sin(t) / n;
  const double ct = std::sqrt(1 - st * st);
  const double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
  return std::abs(rs * rs - rp * rp) / (rs * rs + rp * rp);
}

struct Plot {
  nlohmann::json json;
  testing::RgbImage png;
};

Plot PlotPolarization(const TempDir& dir, const std::string& db, double theta,
                      const std::string& name) {
  const testing::CommandResult r =
      Gonio({"plot", dir.File(db), "--theta", std::to_string(theta), "--polarization", "--map-grid",
             "48", "--json", "-o", dir.File(name)},
            dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  Plot p;
  p.json = nlohmann::json::parse(r.out);
  p.png = testing::ReadPng(dir.File(name));
  EXPECT_TRUE(p.png.ok()) << p.png.error;
  return p;
}

// The picture position of outgoing direction theta_o at picture angle psi = phi_o - phi_i + 180
// (counter-clockwise from the right, where the mirror direction is) on a disc.
void DiscPixel(const nlohmann::json& layout, const char* cx, double theta_o, double rel_phi_deg,
               double* x, double* y) {
  const double r = layout["radius"].get<double>() * theta_o / 90;
  *x = layout[cx].get<double>() + r * std::cos(rel_phi_deg * kPi / 180);
  *y = layout["cy"].get<double>() - r * std::sin(rel_phi_deg * kPi / 180);
}

void RunGonio(const TempDir& dir, const std::vector<std::string>& args, const std::string& db) {
  std::vector<std::string> a = {"run"};
  a.insert(a.end(), args.begin(), args.end());
  a.insert(a.end(), {"--wavelengths", "2", "--quiet", "-o", dir.File(db)});
  const testing::CommandResult r = Gonio(a, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
}

TEST(PlotPolarization, SmoothDielectricMirrorIsFresnelAndSPolarized) {
  TempDir dir;
  const std::string mat =
      dir.Write("black15.textproto", "name: \"black-1.5\"\nbacking { kind: BLACK index: 1.5 }\n");
  RunGonio(dir, {mat, "--theta", "30,56.31,70", "--rays", "400", "--polarimetric"}, "smooth.db");
  for (double theta : {30.0, 56.31, 70.0}) {
    const Plot p = PlotPolarization(dir, "smooth.db", theta, "smooth.png");
    const nlohmann::json& mirror = p.json["slice"]["mirror"];
    ASSERT_TRUE(mirror["polarization"].is_object()) << mirror.dump();
    const double dolp = mirror["polarization"]["dolp"].get<double>();
    const double aop = mirror["polarization"]["aop_deg"].get<double>();
    const double want = FresnelDolp(theta, 1.5);
    // The pixels: the mirror's dot on the DoLP disc in grey level DoLP, on the AoP disc red (s).
    const nlohmann::json& layout = p.json["layout"]["polarization"];
    ASSERT_TRUE(layout["drawn"].get<bool>());
    ASSERT_TRUE(mirror["peak_marked_on_map"].get<bool>());
    double x, y;
    DiscPixel(layout, "dolp_cx", theta, 0, &x, &y);
    const uint8_t* g = p.png.At(int(std::lround(x)), int(std::lround(y)));
    DiscPixel(layout, "aop_cx", theta, 0, &x, &y);
    const uint8_t* h = p.png.At(int(std::lround(x)), int(std::lround(y)));
    std::printf(
        "smooth n 1.5, theta_i %.2f: mirror DoLP %.6f (Fresnel %.6f), AoP %.3g deg; DoLP dot "
        "(%d, %d, %d) = %.4f, AoP dot (%d, %d, %d)\n",
        theta, dolp, want, aop, g[0], g[1], g[2], g[0] / 255.0, h[0], h[1], h[2]);
    EXPECT_NEAR(dolp, want, 1e-3) << theta;
    EXPECT_NEAR(aop, 0.0, 0.5) << theta;
    EXPECT_NEAR(g[0] / 255.0, want, 2.5 / 255) << theta;
    EXPECT_EQ(g[0], g[1]);
    EXPECT_EQ(g[1], g[2]);
    EXPECT_GE(h[0], 250) << theta;
    EXPECT_LE(std::max(h[1], h[2]), 8) << theta;
    if (theta == 56.31) {
      EXPECT_GT(dolp, 0.999);
    }
  }
}

struct V3 {
  double x, y, z;
};
V3 Cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double Dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 Unit(const V3& a) {
  const double l = std::sqrt(Dot(a, a));
  return {a.x / l, a.y / l, a.z / l};
}
V3 Dir(double theta_deg, double phi_deg) {
  const double t = theta_deg * kPi / 180, p = phi_deg * kPi / 180;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

// A microfacet's reflection of natural light is polarized mostly along its own s: normal to the
// plane holding wi and wo (Rs > Rp). Its angle in the s/p frame of wo (storage/mueller.h: x =
// z x wo normalised, y = wo x x), in (-90, 90].
double FacetAopDeg(const V3& wi, const V3& wo) {
  const V3 x = Unit(Cross({0, 0, 1}, wo)), y = Cross(wo, x), s = Unit(Cross(wi, wo));
  double a = std::atan2(Dot(s, y), Dot(s, x)) * 180 / kPi;
  while (a > 90) a -= 180;
  while (a <= -90) a += 180;
  return a;
}

TEST(PlotPolarization, RoughDielectricLobeIsSPolarized) {
  TempDir dir;
  RunGonio(dir, {"rough-interface-1.5", "--theta", "50", "--rays", "20000", "--polarimetric"},
           "rough.db");
  const Plot p = PlotPolarization(dir, "rough.db", 50, "rough.png");
  const nlohmann::json& cells = p.json["map"]["cells"];
  double top = 0;
  for (const nlohmann::json& c : cells) top = std::max(top, c["luminance"].get<double>());
  // Over the lobe (luminance above half the peak): s-polarized, and strongly so.
  double worst_aop = 0, worst_facet = 0, min_dolp = 1, specular_dolp = -1, best = -1;
  int lobe = 0, drawn_red = 0;
  const nlohmann::json& layout = p.json["layout"]["polarization"];
  for (const nlohmann::json& c : cells) {
    if (c["luminance"].get<double>() < 0.5 * top) continue;
    ++lobe;
    const double aop = c["polarization"]["aop_deg"].get<double>();
    const double dolp = c["polarization"]["dolp"].get<double>();
    double d = aop - FacetAopDeg(Dir(50, 0),
                                 Dir(c["theta_deg"].get<double>(), c["phi_deg"].get<double>()));
    d = std::abs(std::remainder(d, 180.0));
    worst_facet = std::max(worst_facet, d);
    worst_aop = std::max(worst_aop, std::abs(aop));
    min_dolp = std::min(min_dolp, dolp);
    // The cell nearest the specular direction (theta 50, phi 180).
    const double th = c["theta_deg"].get<double>(), ph = c["phi_deg"].get<double>();
    const double dist = std::hypot(th - 50, (ph - 180) * std::sin(th * kPi / 180));
    if (best < 0 || dist < best) best = dist, specular_dolp = dolp;
    double x, y;
    DiscPixel(layout, "aop_cx", th, ph + 180, &x, &y);  // picture angle phi_o - phi_i + 180
    const uint8_t* h = p.png.At(int(std::lround(x)), int(std::lround(y)));
    drawn_red += h[0] > 200 && std::max(h[1], h[2]) < 120;
  }
  const double want = FresnelDolp(50, 1.3);
  std::printf(
      "rough-interface-1.5 at theta_i 50: %d lobe cells, |AoP| <= %.2f deg (%.2f from the facet "
      "plane's s), DoLP >= %.3f, %d drawn red (s); DoLP nearest the specular direction %.4f "
      "(facet Fresnel %.4f)\n",
      lobe, worst_aop, worst_facet, min_dolp, drawn_red, specular_dolp, want);
  EXPECT_GT(lobe, 10);
  EXPECT_LT(worst_facet, 1.5);  // 0.38 degrees measured
  EXPECT_LT(worst_aop, 15.0);   // s-polarized, up to the facets' tilt (8.1 measured)
  EXPECT_GT(min_dolp, 0.5);
  EXPECT_GE(drawn_red, lobe * 9 / 10);
  EXPECT_NEAR(specular_dolp, want, 0.01);  // 0.0023 measured
}

TEST(PlotPolarization, LambertianIsDepolarized) {
  TempDir dir;
  const std::string mat = dir.Write(
      "lambert.textproto",
      "name: \"lambert-0.6\"\nbacking { kind: LAMBERTIAN reflectance { wavelength_nm: 500 "
      "value: 0.6 } }\n");
  RunGonio(dir, {mat, "--theta", "30", "--rays", "4000", "--polarimetric"}, "lambert.db");
  const Plot p = PlotPolarization(dir, "lambert.db", 30, "lambert.png");
  double worst = 0;
  int lit = 0;
  for (const nlohmann::json& c : p.json["map"]["cells"]) {
    if (!c["polarization"].is_object()) continue;
    ++lit;
    worst = std::max(worst, c["polarization"]["dolp"].get<double>());
  }
  std::printf("Lambertian: %d lit map cells, largest DoLP %.3g\n", lit, worst);
  EXPECT_GT(lit, 1000);
  EXPECT_LT(worst, 1e-9);
}

TEST(PlotPolarization, PlainDatabaseNamesPolarimetric) {
  TempDir dir;
  RunGonio(dir, {"rough-interface-1.5", "--theta", "30", "--rays", "500"}, "plain.db");
  const testing::CommandResult r = Gonio(
      {"plot", dir.File("plain.db"), "--theta", "30", "--polarization", "-o", dir.File("p.png")},
      dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.Describe().find("--polarimetric"), std::string::npos) << r.Describe();
  EXPECT_NE(r.Describe().find("--polarization"), std::string::npos) << r.Describe();
}

}  // namespace
}  // namespace gonio
