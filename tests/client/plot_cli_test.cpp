// `gonio plot` through the real CLI, on databases made with `gonio run`: an ideal Lambertian
// reflector of albedo 0.6 (f = 0.6/pi everywhere) and a glass pane (reflection and
// transmission). The --json numbers must equal `gonio eval --json` / `gonio albedo --json` at the
// same directions; the PNG must decode to the requested size with the Lambertian semicircle where
// the closed form puts it; the SVG must parse; `--job` fetches a finished job's database into the
// cache; bad input fails by name with a non-zero exit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <pugixml.hpp>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/storage/database.h"
#include "image_util.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

constexpr const char* kLambertian = R"(name: "ideal-lambertian-0.6"
description: "no layers over an ideal Lambertian backing of reflectance 0.6"
backing {
  kind: LAMBERTIAN
  reflectance { wavelength_nm: 380 wavelength_nm: 780 value: 0.6 value: 0.6 }
}
)";

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Equal to the last few bits: both sides evaluate the same sphere through the storage library,
// the plot with the incident direction as a vector, eval with its angles.
void ExpectSame(double plotted, double evaluated, const std::string& where) {
  EXPECT_NEAR(plotted, evaluated, 1e-12 * std::max(1.0, std::abs(evaluated))) << where;
}

class PlotCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    dir_->Write("lambert.textproto", kLambertian);
    const testing::CommandResult lambert =
        testing::Gonio({"run", "lambert.textproto", "--theta", "0,30,60", "--rays", "40000", "-o",
                        "lambert.db", "--quiet"},
                       dir_->path());
    ASSERT_EQ(lambert.exit_code, 0) << lambert.Describe();
    const testing::CommandResult pane = testing::Gonio(
        {"run", "glass-pane", "--theta", "0,30,60", "--rays", "500", "-o", "pane.db", "--quiet"},
        dir_->path());
    ASSERT_EQ(pane.exit_code, 0) << pane.Describe();
    // A mirror spike over a lobe (issue 30): the flat top's delta cell (~10^4 /sr) over the
    // platelets' lobe (~1 /sr).
    const testing::CommandResult irid = testing::Gonio(
        {"run", "iridescent-blue", "--theta", "40", "--rays", "5000", "-o", "irid.db", "--quiet"},
        dir_->path());
    ASSERT_EQ(irid.exit_code, 0) << irid.Describe();
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::CommandResult Plot(std::vector<std::string> args) {
    args.insert(args.begin(), "plot");
    return testing::Gonio(args, dir_->path());
  }
  // Every `stride`-th slice direction and map cell of a plot --json against gonio eval, and the
  // albedo against gonio albedo.
  static void CompareWithEval(const std::string& db, const std::string& theta,
                              const testing::Json& j, int stride) {
    const std::string in = theta + ",0";
    const testing::Json& dirs = j["slice"]["directions"];
    const testing::Json& curves = j["slice"]["curves"];
    int compared = 0;
    for (size_t k = 0; k < dirs.array.size(); k += stride) {
      const testing::Json& d = dirs.array[k];
      const std::string out = Num(d["theta_deg"].number) + "," + Num(d["phi_deg"].number);
      const testing::CommandResult e =
          testing::Gonio({"eval", db, "--in", in, "--out", out, "--json"}, dir_->path());
      ASSERT_EQ(e.exit_code, 0) << e.Describe();
      const std::vector<double> f = testing::ParseJson(e.out)["value"].Numbers();
      for (const testing::Json& c : curves.array) {
        if (!c.Has("bin")) continue;  // the luminance curve: not an eval output
        ExpectSame(c["values"].Numbers()[k], f[size_t(c["bin"].number)],
                   db + " slice " + out + " bin " + Num(c["bin"].number));
      }
      ++compared;
    }
    const testing::Json& cells = j["map"]["cells"];
    for (size_t k = 0; k < cells.array.size(); k += stride * 7) {
      const testing::Json& c = cells.array[k];
      const std::string out = Num(c["theta_deg"].number) + "," + Num(c["phi_deg"].number);
      const testing::CommandResult e =
          testing::Gonio({"eval", db, "--in", in, "--out", out, "--json"}, dir_->path());
      ASSERT_EQ(e.exit_code, 0) << e.Describe();
      const std::vector<double> f = testing::ParseJson(e.out)["value"].Numbers();
      const std::vector<double> v = c["value"].Numbers();
      ASSERT_EQ(v.size(), f.size());
      for (size_t b = 0; b < f.size(); ++b) ExpectSame(v[b], f[b], db + " map " + out);
      ++compared;
    }
    const testing::CommandResult a =
        testing::Gonio({"albedo", db, "--theta", theta, "--phi", "0", "--json"}, dir_->path());
    ASSERT_EQ(a.exit_code, 0) << a.Describe();
    const testing::Json aj = testing::ParseJson(a.out);
    for (const char* key : {"reflectance", "transmittance"}) {
      const std::vector<double> want = aj[key].Numbers(), got = j["albedo"][key].Numbers();
      ASSERT_EQ(want.size(), got.size());
      for (size_t b = 0; b < want.size(); ++b) ExpectSame(got[b], want[b], db + " " + key);
    }
    std::printf("%s at theta %s: %d directions equal gonio eval\n", db.c_str(), theta.c_str(),
                compared);
    EXPECT_GT(compared, 20);
  }
  static testing::TempDir* dir_;
};
testing::TempDir* PlotCli::dir_ = nullptr;

TEST_F(PlotCli, JsonEqualsEvalAtSampledAndInterpolatedDirections) {
  for (const char* theta : {"30", "45"}) {
    const testing::CommandResult r =
        Plot({"lambert.db", "--theta", theta, "-o", "l.png", "--json", "--map-grid", "24"});
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    const testing::Json j = testing::ParseJson(r.out);
    EXPECT_EQ(j["material"].string, "ideal-lambertian-0.6");
    EXPECT_EQ(j["interpolated"].boolean, std::string(theta) == "45");
    CompareWithEval("lambert.db", theta, j, 9);
  }
  // Reflection and transmission: the slice goes round the full circle.
  const testing::CommandResult r =
      Plot({"pane.db", "--theta", "45", "-o", "p.svg", "--json", "--map-grid", "16", "--log"});
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  EXPECT_TRUE(j["slice"]["transmission"].boolean);
  EXPECT_TRUE(j["slice"]["log_scale"].boolean);
  double max_theta = 0;
  for (const testing::Json& d : j["slice"]["directions"].array) {
    max_theta = std::max(max_theta, d["theta_deg"].number);
  }
  EXPECT_EQ(max_theta, 180.0);
  CompareWithEval("pane.db", "45", j, 17);
}

TEST_F(PlotCli, PngDecodesToTheSizeWithTheLambertianSemicircle) {
  const testing::CommandResult r =
      Plot({"lambert.db", "--theta", "30", "-o", "lambert.png", "--size", "960x640", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const testing::RgbImage img = testing::ReadPng(dir_->File("lambert.png"));
  ASSERT_TRUE(img.ok()) << img.error;
  EXPECT_EQ(img.width, 960);
  EXPECT_EQ(img.height, 640);
  const testing::Json& polar = j["layout"]["polar"];
  const double cx = polar["cx"].number, cy = polar["cy"].number, radius = polar["radius"].number;
  const double r_max = polar["r_max"].number;
  // The closed form: f = 0.6/pi at every angle. Each point of the simulated curve carries its
  // cell's Monte Carlo noise (about 10% with 4e4 rays); their mean over the slice must be within
  // 2% of it. And there must be ink where each plotted point is.
  const std::vector<double> y = j["slice"]["curves"].array.back()["values"].Numbers();
  const testing::Json& dirs = j["slice"]["directions"];
  double sum = 0;
  int n = 0;
  for (size_t k = 0; k < dirs.array.size(); ++k) {
    if (std::abs(dirs.array[k]["angle_deg"].number) > 80) continue;
    EXPECT_NEAR(y[k], 0.6 / kPi, 0.35 * 0.6 / kPi) << dirs.array[k]["angle_deg"].number;
    sum += y[k], ++n;
  }
  std::printf("mean luminance over the slice %.5f /sr, closed form 0.6/pi = %.5f\n", sum / n,
              0.6 / kPi);
  EXPECT_NEAR(sum / n, 0.6 / kPi, 0.02 * 0.6 / kPi);
  int inked = 0, tried = 0;
  for (size_t k = 4; k < dirs.array.size(); k += 8) {
    const double a = dirs.array[k]["angle_deg"].number;
    if (std::abs(a) > 85) continue;
    const double r = radius * y[k] / r_max, t = a * kPi / 180;
    ++tried;
    if (img.InkNear(cx + r * std::sin(t), cy - r * std::cos(t), 3) > 120) ++inked;
  }
  EXPECT_GT(tried, 15);
  EXPECT_EQ(inked, tried);
  // Half way to the curve, between rings and spokes: background.
  for (int a : {-75, -45, -15, 45, 75}) {
    const double r = radius * 0.075 / r_max, t = a * kPi / 180;
    EXPECT_EQ(
        img.Ink(int(std::lround(cx + r * std::sin(t))), int(std::lround(cy - r * std::cos(t)))), 0)
        << a;
  }
  // The map of a grey reflector is grey: equal channels, not black, near the centre.
  const testing::Json& map = j["layout"]["map"];
  const uint8_t* c = img.At(int(map["cx"].number + 0.3 * map["radius"].number),
                            int(map["cy"].number + 0.3 * map["radius"].number));
  EXPECT_GT(c[0], 100);
  EXPECT_NEAR(c[0], c[1], 8);
  EXPECT_NEAR(c[1], c[2], 8);
}

// The error bars: sqrt(sum_k w_k^2 var_k), var_k the sum of sample k's records' variances per bin
// -- at a sampled direction (w = 1) and half way between two (w = 1/2 each).
TEST_F(PlotCli, AlbedoErrorBarsComeFromTheStoredVariance) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dir_->File("lambert.db"));
  ASSERT_TRUE(db.ok()) << db.status();
  auto variance = [&](double theta) {
    std::vector<double> v(db->sphere.wavelength_nm_size(), 0.0);
    for (const proto::IncidentSample& s : db->sphere.incident()) {
      if (s.incident().theta_deg() != theta) continue;
      for (const proto::CellRecord& r : s.records()) {
        for (int b = 0; b < r.variance_size(); ++b) v[b] += r.variance(b);
      }
    }
    return v;
  };
  const std::vector<double> v30 = variance(30), v60 = variance(60);
  for (const char* theta : {"30", "45"}) {
    const testing::CommandResult r =
        Plot({"lambert.db", "--theta", theta, "-o", "e.svg", "--json", "--map-grid", "4"});
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    const std::vector<double> sigma =
        testing::ParseJson(r.out)["albedo"]["reflectance_sigma"].Numbers();
    ASSERT_EQ(sigma.size(), v30.size());
    for (size_t b = 0; b < sigma.size(); ++b) {
      const double want =
          std::string(theta) == "30" ? std::sqrt(v30[b]) : std::sqrt(0.25 * v30[b] + 0.25 * v60[b]);
      EXPECT_GT(want, 0);
      EXPECT_NEAR(sigma[b], want, 1e-12 * want) << theta << " bin " << b;
    }
    std::printf("theta %s: albedo sigma %.3g in bin 0\n", theta, sigma[0]);
  }
}

// iridescent-blue at 40 degrees with --log (issue 30): the spike is a marker, so the radius keeps
// the lobe's scale, and the log floor comes from the data, so the platelets' lobe (~0.6 /sr) is
// drawn decades above it. A four-decade floor under the spike's decade (10 /sr) hid it.
TEST_F(PlotCli, LogSliceShowsThePlateletLobeAboveTheFloorUnderASpike) {
  const testing::CommandResult r =
      Plot({"irid.db", "--theta", "40", "--log", "-o", "irid.png", "--json", "--map-grid", "32"});
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const testing::Json& spike = j["slice"]["spike"];
  const testing::Json& polar = j["layout"]["polar"];
  const double floor = polar["r_min"].number, r_max = polar["r_max"].number;
  EXPECT_EQ(j["slice"]["log_floor"].number, floor);
  // The lobe: the largest luminance within 15 degrees of the mirror direction, off the mirror.
  const std::vector<double> y = j["slice"]["curves"].array.back()["values"].Numbers();
  const testing::Json& dirs = j["slice"]["directions"];
  double lobe = 0;
  for (size_t k = 0; k < dirs.array.size(); ++k) {
    const double a = dirs.array[k]["angle_deg"].number;
    if (std::abs(a - 40) > 15 || a == 40) continue;
    lobe = std::max(lobe, y[k]);
  }
  std::printf(
      "iridescent-blue at 40: spike %s at %g deg, Y %.4g /sr; lobe %.4g /sr; axes %.3g "
      "to %.3g /sr (log)\n",
      spike["present"].boolean ? "marked" : "not marked", spike["angle_deg"].number,
      spike["luminance"].number, lobe, floor, r_max);
  EXPECT_TRUE(spike["present"].boolean);
  EXPECT_EQ(spike["angle_deg"].number, 40);
  EXPECT_GT(spike["luminance"].number, 1e3);
  EXPECT_GT(lobe, 0.2);
  EXPECT_LT(lobe, 5.0);
  EXPECT_LE(floor, lobe / 10) << "the lobe must stand at least a decade above the floor";
  // The radius: the decade above the largest value drawn off the spike (any curve), far below
  // the spike.
  double drawn = 0;
  for (const testing::Json& c : j["slice"]["curves"].array) {
    const std::vector<double> v = c["values"].Numbers();
    for (size_t k = 0; k < v.size(); ++k) {
      if (dirs.array[k]["angle_deg"].number != spike["angle_deg"].number) {
        drawn = std::max(drawn, v[k]);
      }
    }
  }
  EXPECT_LE(r_max, 10 * drawn) << "the radius must keep the lobe's scale, not the spike's";
  EXPECT_LT(r_max, spike["luminance"].number / 100);
  // The PNG: ink on the lobe, where the layout puts its luminance at 45 degrees.
  const testing::RgbImage img = testing::ReadPng(dir_->File("irid.png"));
  ASSERT_TRUE(img.ok()) << img.error;
  for (size_t k = 0; k < dirs.array.size(); ++k) {
    if (dirs.array[k]["angle_deg"].number != 45) continue;
    const double rr = polar["radius"].number * std::log10(y[k] / floor) / std::log10(r_max / floor);
    const double t = 45 * kPi / 180;
    EXPECT_GT(img.InkNear(polar["cx"].number + rr * std::sin(t),
                          polar["cy"].number - rr * std::cos(t), 3),
              120);
  }
  // The map's colour bar is in its colour: a blue paint's bar is blue.
  const std::vector<double> bar = j["map"]["bar"]["linear_srgb"].Numbers();
  ASSERT_EQ(bar.size(), 3u);
  EXPECT_EQ(bar[2], 1.0);
  EXPECT_LT(bar[0], 0.5);
  // --floor sets the centre; a floor above the slice's values is refused by name.
  const testing::CommandResult f =
      Plot({"irid.db", "--theta", "40", "--log", "--floor", "0.01", "-o", "f.png", "--json"});
  ASSERT_EQ(f.exit_code, 0) << f.Describe();
  EXPECT_EQ(testing::ParseJson(f.out)["layout"]["polar"]["r_min"].number, 0.01);
  const testing::CommandResult bad =
      Plot({"irid.db", "--theta", "40", "--log", "--floor", "100", "-o", "f.png"});
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("--floor"));
}

TEST_F(PlotCli, SvgParsesAsXml) {
  const testing::CommandResult r = Plot({"pane.db", "--theta", "30", "-o", "pane.svg"});
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("wrote pane.svg (1200x800)"));
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_file(dir_->File("pane.svg").c_str());
  ASSERT_TRUE(parsed) << parsed.description();
  EXPECT_EQ(std::string(doc.child("svg").attribute("width").value()), "1200pt");
  EXPECT_GT(doc.select_nodes("//*[local-name()='path']").size(), 50u);
  EXPECT_EQ(doc.select_nodes("//*[local-name()='image']").size(), 1u);
}

TEST_F(PlotCli, BadInputFailsByName) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"missing.db", "--theta", "30", "-o", "x.png"}, "missing.db: no such file"},
      {{"lambert.db", "--theta", "75", "-o", "x.png"},
       "outside the sampled range: theta [0, 60] degrees"},
      {{"lambert.db", "--theta", "30", "-o", "x.jpg"}, "unknown image format '.jpg'"},
      {{"lambert.db", "--theta", "30", "-o", "x.png", "--size", "0x800"}, "--size"},
      {{"lambert.db", "--theta", "30", "-o", "x.png", "--size", "wide"}, "WIDTHxHEIGHT"},
      {{"lambert.db", "--theta", "30", "-o", "x.png", "--wavelengths-nm", "300"},
       "300 nm is outside"},
      {{"lambert.textproto", "--theta", "30", "-o", "x.png"}, "lambert.textproto"},
  };
  for (const Case& c : cases) {
    const testing::CommandResult r = Plot(c.args);
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_THAT(r.err, HasSubstr(c.message)) << r.Describe();
  }
  EXPECT_FALSE(std::filesystem::exists(dir_->File("x.png")));
  EXPECT_FALSE(std::filesystem::exists(dir_->File("x.jpg")));
}

// Issue 26, plots and maps: glossy databases made with `gonio run` (rough-interface-3 and
// paint-rough-3, theta 20, 30 and 40, 2 x 10^4 rays).
class PlotLobe : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    for (const char* name : {"rough-interface-3", "paint-rough-3"}) {
      const testing::CommandResult r =
          testing::Gonio({"run", name, "--theta", "20,30,40", "--rays", "20000", "-o",
                          std::string(name) + ".db", "--quiet"},
                         dir_->path());
      ASSERT_EQ(r.exit_code, 0) << r.Describe();
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::Json PlotJson(const std::string& db, const std::string& theta,
                                const std::string& png, const std::string& step = "1") {
    const testing::CommandResult r = testing::Gonio(
        {"plot", db, "--theta", theta, "--step", step, "-o", png, "--json"}, dir_->path());
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    return testing::ParseJson(r.out);
  }
  static std::vector<double> Luminance(const testing::Json& j) {
    for (const testing::Json& c : j["slice"]["curves"].array) {
      if (!c.Has("bin")) return c["values"].Numbers();
    }
    ADD_FAILURE() << "no luminance curve";
    return {};
  }
  static testing::TempDir* dir_;
};
testing::TempDir* PlotLobe::dir_ = nullptr;

// The slice's adjacent points differ by at most 3% wherever the luminance exceeds 30% of the
// slice's peak, at a sampled theta (30) and between samples (35). At 0.25 degrees apart: the
// body light of paint-rough-3 falls 7.5% per degree near theta_o 75 on the light's side (a
// 0.1-degree scan is smooth there), so 1-degree points cannot meet 3% on the paint itself.
// Before issue 26's continuous query, the cells' edges stepped 23-45% (issue 26).
TEST_F(PlotLobe, TheSliceHasNoStepAboveThreePercentInTheLobe) {
  for (const char* db : {"rough-interface-3.db", "paint-rough-3.db"}) {
    for (const char* theta : {"30", "35"}) {
      const testing::Json j = PlotJson(db, theta, "steps.png", "0.25");
      const std::vector<double> v = Luminance(j);
      const testing::Json& dirs = j["slice"]["directions"];
      ASSERT_EQ(v.size(), dirs.array.size());
      ASSERT_GT(v.size(), 600u);
      const double peak = *std::max_element(v.begin(), v.end());
      double worst = 0, where = 0;
      int steps = 0;
      for (size_t k = 0; k + 1 < v.size(); ++k) {
        if (!(v[k] > 0.3 * peak && v[k + 1] > 0.3 * peak)) continue;
        ++steps;
        const double s = std::abs(v[k + 1] / v[k] - 1);
        if (s > worst) worst = s, where = dirs.array[k]["angle_deg"].number;
      }
      std::printf("%s at theta %s: %d steps of 0.25 deg in the lobe, worst %.4f at %+.2f deg\n", db,
                  theta, steps, worst, where);
      EXPECT_GT(steps, 100) << db << " " << theta;
      EXPECT_LE(worst, 0.03) << db << " " << theta << " at " << where;
    }
  }
}

// A lobe on one side: rough-interface-3 at 30 degrees reflects towards its mirror direction
// (phi 180, drawn to the right of the slice and of the map: the light's azimuth is to the left),
// 20x brighter there than at the light's side. The JSON, the slice's curve and the map must all
// put it there, so a mirrored slice or a turned map fails.
TEST_F(PlotLobe, TheLobeIsDrawnOnItsMirrorSide) {
  const testing::Json j = PlotJson("rough-interface-3.db", "30", "side.png");
  const std::vector<double> v = Luminance(j);
  const testing::Json& dirs = j["slice"]["directions"];
  auto at = [&](double angle) {
    for (size_t k = 0; k < dirs.array.size(); ++k) {
      if (std::abs(dirs.array[k]["angle_deg"].number - angle) < 1e-9) return k;
    }
    ADD_FAILURE() << "no slice point at " << angle;
    return size_t(0);
  };
  const size_t mirror = at(40), light = at(-40);
  EXPECT_NEAR(dirs.array[mirror]["phi_deg"].number, 180, 1e-9);
  EXPECT_NEAR(dirs.array[light]["phi_deg"].number, 0, 1e-9);
  std::printf("rough-interface-3 at 30: luminance %.4f at +40 (phi 180), %.5f at -40 (phi 0)\n",
              v[mirror], v[light]);
  EXPECT_GT(v[mirror], 10 * v[light]);

  const testing::RgbImage img = testing::ReadPng(dir_->File("side.png"));
  ASSERT_TRUE(img.ok()) << img.error;
  const testing::Json& polar = j["layout"]["polar"];
  const double cx = polar["cx"].number, cy = polar["cy"].number, radius = polar["radius"].number;
  const double r_max = polar["r_max"].number;
  // The curve passes through the lobe's value at +40 (right), and nothing is drawn at that
  // radius at -40 (left), where a mirrored slice would put it.
  const double t = 40 * kPi / 180, rr = radius * v[mirror] / r_max;
  EXPECT_GT(img.InkNear(cx + rr * std::sin(t), cy - rr * std::cos(t), 3), 120);
  EXPECT_LT(img.InkNear(cx - rr * std::sin(t), cy - rr * std::cos(t), 1), 40);
  // The map, azimuthal equidistant (radius theta / 90): brighter at (40, 180) on the right than
  // at (40, 0) on the left.
  const testing::Json& map = j["layout"]["map"];
  const double mx = map["cx"].number, my = map["cy"].number, mr = map["radius"].number;
  auto brightness = [&](double x, double y) {
    const uint8_t* p = img.At(int(std::lround(x)), int(std::lround(y)));
    return int(p[0]) + int(p[1]) + int(p[2]);
  };
  const int right = brightness(mx + mr * 40.0 / 90, my), left = brightness(mx - mr * 40.0 / 90, my);
  std::printf("map brightness at (40, 180) %d, at (40, 0) %d\n", right, left);
  EXPECT_GT(right, left + 60);
}

TEST(PlotJob, FetchesAFinishedJobIntoTheCacheAndNamesAnUnknownOne) {
  testing::TempDir dir;
  ::setenv("XDG_CACHE_HOME", dir.File("cache").c_str(), 1);  // children inherit it
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  testing::BackgroundProcess worker(
      {testing::BinaryPath("gonio-worker"), "--coordinator", coordinator.address, "--threads", "1"},
      dir.path(), dir.File("worker"));
  const testing::CommandResult unknown =
      testing::Gonio({"plot", "--job", "no-such-job", "--theta", "0", "-o", "j.png",
                      "--coordinator", coordinator.address},
                     dir.path());
  EXPECT_NE(unknown.exit_code, 0) << unknown.Describe();
  EXPECT_THAT(unknown.err, HasSubstr("no-such-job"));

  const testing::CommandResult submit =
      testing::Gonio({"submit", "glass-pane", "--theta", "0,30", "--rays", "200", "--json",
                      "--coordinator", coordinator.address},
                     dir.path());
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  const std::string job = testing::ParseJson(submit.out)["job_id"].string;
  const testing::CommandResult watch =
      testing::Gonio({"watch", job, "--coordinator", coordinator.address}, dir.path());
  ASSERT_EQ(watch.exit_code, 0) << watch.Describe();
  const testing::CommandResult plot =
      testing::Gonio({"plot", "--job", job, "--theta", "15", "-o", "j.png", "--json", "--map-grid",
                      "8", "--coordinator", coordinator.address},
                     dir.path());
  ASSERT_EQ(plot.exit_code, 0) << plot.Describe();
  const std::string cached = testing::ParseJson(plot.out)["database"].string;
  const testing::CommandResult info = testing::Gonio({"info", cached, "--json"}, dir.path());
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  EXPECT_EQ(cached,
            dir.File("cache") + "/gonio/" + testing::ParseJson(info.out)["sha256"].string + ".db");
  EXPECT_TRUE(testing::ReadPng(dir.File("j.png")).ok());
  ::unsetenv("XDG_CACHE_HOME");
}

}  // namespace
}  // namespace gonio
