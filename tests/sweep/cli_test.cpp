// `gonio sweep` through the real binary: the thin-film sweep of the issue against Airy per bin,
// its tables, and bad input refused before anything runs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_process.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "thin_stack.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(SweepCli, ThinFilmThicknessesMatchAiryPerBin) {
  testing::TempDir dir;
  const testing::CommandResult r = testing::Gonio(
      {"sweep", "thin-film-310.5", "--set", "layers[0].optical_thickness_nm=250,310.5,370",
       "--theta", "0", "--rays", "200", "-o", "out", "--json", "--quiet"},
      dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  EXPECT_EQ(testing::ParseJson(Slurp(dir.File("out/sweep.json")))["runs"].array.size(), 3u);
  ASSERT_EQ(j["runs"].array.size(), 3u);
  const std::string csv = Slurp(dir.File("out/sweep.csv"));
  EXPECT_THAT(csv, HasSubstr("layers[0].optical_thickness_nm,database,specular_L_0"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);
  const double thickness[3] = {250, 310.5, 370};
  double worst = 0;
  for (int i = 0; i < 3; ++i) {
    const testing::Json& run = j["runs"].array[i];
    EXPECT_EQ(run["value"].number, thickness[i]);
    EXPECT_EQ(run["values"]["layers[0].optical_thickness_nm"].number, thickness[i]);
    ASSERT_EQ(run["measure"]["specular"].array.size(), 1u);  // theta 0
    absl::StatusOr<storage::BrdfDatabase> db =
        storage::ReadBrdfDatabase(dir.File(run["database"].string));
    ASSERT_TRUE(db.ok()) << db.status();
    EXPECT_EQ(db->material.layers(0).optical_thickness_nm(), thickness[i]);
    absl::StatusOr<storage::Albedo> a = storage::InterpolatedAlbedo(db->sphere, 0, 0);
    ASSERT_TRUE(a.ok()) << a.status();
    proto::SamplingPlan plan;
    plan.set_wavelengths(uint32_t(a->reflectance.size()));
    plan.set_min_nm(db->sphere.min_nm());
    plan.set_max_nm(db->sphere.max_nm());
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    for (size_t b = 0; b < bins.size(); ++b) {
      const double airy =
          testing::SimpsonMean(1.0 / bins[b].hi_nm, 1.0 / bins[b].lo_nm, 64, [&](double sigma) {
            return testing::ThinStackRT(1.0, 1.0, 0.0, {{2.3, thickness[i] / 2.3}}, sigma).R();
          });
      worst = std::max(worst, std::abs(a->reflectance[b] - airy));
      EXPECT_NEAR(a->reflectance[b], airy, 2e-3) << thickness[i] << " nm, bin " << b;
    }
  }
  std::printf("largest |R - Airy| over the three films' bins: %.3g\n", worst);
}

// `gonio plot --sweep DIR` plots what sweep.json holds: the swept values on the x axis and each
// reading's L*, a*, b* as written there.
TEST(SweepCli, PlotSweepDrawsTheTablesNumbers) {
  testing::TempDir dir;
  const testing::CommandResult r = testing::Gonio(
      {"sweep", "thin-film-310.5", "--set", "layers[0].optical_thickness_nm=250,310.5,370",
       "--theta", "0,30", "--rays", "50", "-o", "out", "--json", "--quiet"},
      dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json sweep = testing::ParseJson(r.out);
  const testing::CommandResult p =
      testing::Gonio({"plot", "--sweep", "out", "-o", "sweep.png", "--json"}, dir.path());
  ASSERT_EQ(p.exit_code, 0) << p.Describe();
  const testing::Json j = testing::ParseJson(p.out);
  EXPECT_EQ(j["parameter"].string, "layers[0].optical_thickness_nm");
  EXPECT_EQ(j["x"].Numbers(), (std::vector<double>{250, 310.5, 370}));
  bool found = false;
  for (const testing::Json& t : j["trajectories"].array) {
    if (t["label"].string != "specular 30") continue;
    found = true;
    for (int i = 0; i < 3; ++i) {
      const std::vector<double> lab =
          sweep["runs"].array[i]["measure"]["specular"].array[1]["lab"].Numbers();
      EXPECT_DOUBLE_EQ(t["l"].Numbers()[i], lab[0]);
      EXPECT_DOUBLE_EQ(t["a"].Numbers()[i], lab[1]);
      EXPECT_DOUBLE_EQ(t["b"].Numbers()[i], lab[2]);
    }
  }
  EXPECT_TRUE(found) << p.out;
  EXPECT_EQ(Slurp(dir.File("sweep.png")).substr(1, 3), "PNG");
  const testing::CommandResult missing =
      testing::Gonio({"plot", "--sweep", "absent", "-o", "x.png"}, dir.path());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_THAT(missing.err, HasSubstr("absent/sweep.json: no such file"));
  const testing::CommandResult no_theta = testing::Gonio(
      {"plot", sweep["runs"].array[0]["database"].string, "-o", "x.png"}, dir.path());
  EXPECT_NE(no_theta.exit_code, 0);
  EXPECT_THAT(no_theta.err, HasSubstr("--theta is required"));
}

TEST(SweepCli, BadInputIsRefusedBeforeAnythingRuns) {
  testing::TempDir dir;
  struct Case {
    std::string set, message;
  };
  for (const Case& c : std::vector<Case>{
           {"layers[0].optical_thicknes_nm=250", "nearest: layers[0].optical_thickness_nm"},
           {"layers[0].optical_thickness_nm=abc", "'abc' is not a number (double)"},
           {"layers[0].optical_thickness_nm=", "no values (an empty range)"},
           {"layers[0].optical_thickness_nm=250,-1", "variant layers[0].optical_thickness_nm=-1"},
           {"layers[3].index=2", "layers[3]: the material has 1 layers"}}) {
    const testing::CommandResult r = testing::Gonio(
        {"sweep", "thin-film-310.5", "--set", c.set, "--theta", "0", "--rays", "10", "-o", "out"},
        dir.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.set;
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(std::filesystem::exists(dir.File("out"))) << c.set << ": something was written";
  }
}

}  // namespace
}  // namespace gonio
