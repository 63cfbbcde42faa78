// Integration: the capture sphere through the real CLI. `gonio run glass-pane` at theta 0, 10,
// ..., 80; `gonio albedo` and `gonio eval` anywhere inside the sampled range (interpolated),
// a clear OUT_OF_RANGE error outside it; `gonio info` with cells per level, records and bytes;
// and the database read by a plain `sqlite3` shell when one is installed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_process.h"
#include "fresnel.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

class GlassPaneCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const testing::CommandResult run =
        testing::Gonio({"run", "glass-pane", "--theta", "0,10,20,30,40,50,60,70,80", "--rays",
                        "500", "-o", "pane.db", "--quiet"},
                       dir_->path());
    ASSERT_EQ(run.exit_code, 0) << run.Describe();
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* GlassPaneCli::dir_ = nullptr;

TEST_F(GlassPaneCli, AlbedoBetweenSampledAnglesMatchesFresnel) {
  for (const char* theta : {"35", "30", "72.5"}) {
    const testing::CommandResult r = testing::Gonio(
        {"albedo", "pane.db", "--theta", theta, "--phi", "15", "--json"}, dir_->path());
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    const testing::Json j = testing::ParseJson(r.out);
    const std::vector<double> refl = j["reflectance"].Numbers();
    ASSERT_EQ(refl.size(), 20u);
    const double fresnel = testing::SlabReflectance(1.5, std::stod(theta));
    std::printf("gonio albedo --theta %s: R %.5f, slab Fresnel %.5f\n", theta, refl[10], fresnel);
    // Linear interpolation between 70 and 80 degrees misses the curvature by ~0.02 there.
    const double tol = std::string(theta) == "72.5" ? 0.03 : 0.005;
    for (double v : refl) EXPECT_NEAR(v, fresnel, tol) << theta;
  }
  const testing::CommandResult text =
      testing::Gonio({"albedo", "pane.db", "--theta", "35"}, dir_->path());
  EXPECT_EQ(text.exit_code, 0) << text.Describe();
  EXPECT_THAT(text.out, HasSubstr("interpolated between sampled directions"));
}

TEST_F(GlassPaneCli, EvalAnywhereInTheRangeAndAClearErrorOutside) {
  const testing::CommandResult mirror = testing::Gonio(
      {"eval", "pane.db", "--in", "35,20", "--out", "35,200", "--json"}, dir_->path());
  ASSERT_EQ(mirror.exit_code, 0) << mirror.Describe();
  const std::vector<double> f = testing::ParseJson(mirror.out)["value"].Numbers();
  ASSERT_EQ(f.size(), 20u);
  EXPECT_GT(f[0], 1e3);  // the specular delta over the pole cell's projected solid angle
  const testing::CommandResult through = testing::Gonio(
      {"eval", "pane.db", "--in", "35,20", "--out", "145,200", "--json"}, dir_->path());
  ASSERT_EQ(through.exit_code, 0) << through.Describe();
  EXPECT_GT(testing::ParseJson(through.out)["value"].Numbers()[0], f[0]);
  const testing::CommandResult off = testing::Gonio(
      {"eval", "pane.db", "--in", "35,20", "--out", "20,200", "--json"}, dir_->path());
  ASSERT_EQ(off.exit_code, 0) << off.Describe();
  EXPECT_EQ(testing::ParseJson(off.out)["value"].Numbers()[0], 0.0);

  // Issue 10 item 3: the delta's height at a sampled angle. The pane's record is alone in its
  // pole cell, so `gonio eval` at the mirror direction (straight through) times that cell's
  // projected solid angle in the sample's own frame (eq. 9) is the slab's reflectance
  // (transmittance).
  const testing::CommandResult info = testing::Gonio({"info", "pane.db", "--json"}, dir_->path());
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  const int level = int(testing::ParseJson(info.out)["cells_per_level"].Numbers().size()) - 1;
  for (const bool through : {false, true}) {
    const testing::CommandResult at30 = testing::Gonio(
        {"eval", "pane.db", "--in", "30,20", "--out", through ? "150,200" : "30,200", "--json"},
        dir_->path());
    ASSERT_EQ(at30.exit_code, 0) << at30.Describe();
    const std::vector<double> v = testing::ParseJson(at30.out)["value"].Numbers();
    ASSERT_EQ(v.size(), 20u);
    // The pane's ambient and backing are air.
    const storage::Rotation own = through ? storage::TransmissionTransform(30, 20, 1.0, 1.0)
                                          : storage::ReflectionTransform(30, 20);
    const storage::Triangle c =
        storage::CellTriangle(storage::LocateCell({0, 0, 1}, level));  // Tr and Tt: to +z
    const double p = storage::PolygonProjectedSolidAngle(storage::ClipToHemisphere(
        storage::Triangle{own.ApplyInverse(c.a), own.ApplyInverse(c.b), own.ApplyInverse(c.c)},
        !through));
    const double slab =
        through ? testing::SlabTransmittance(1.5, 30) : testing::SlabReflectance(1.5, 30);
    double worst = 0;
    for (double x : v) {
      worst = std::max(worst, std::abs(x * p - slab));
      EXPECT_NEAR(x * p, slab, 2e-4) << (through ? "T" : "R");  // 5.6e-5 seen
    }
    std::printf("eval at 30 %s: f x P %.6f, slab %.6f; worst bin off by %.1e\n",
                through ? "straight through" : "mirror", v[10] * p, slab, worst);
  }

  const testing::CommandResult outside =
      testing::Gonio({"eval", "pane.db", "--in", "85,0", "--out", "85,180"}, dir_->path());
  EXPECT_EQ(outside.exit_code, 2) << outside.Describe();
  EXPECT_THAT(outside.err, HasSubstr("outside the sampled range: theta [0, 80] degrees"));
  const testing::CommandResult albedo_outside =
      testing::Gonio({"albedo", "pane.db", "--theta", "80.5"}, dir_->path());
  EXPECT_EQ(albedo_outside.exit_code, 2) << albedo_outside.Describe();
  EXPECT_THAT(albedo_outside.err, HasSubstr("outside the sampled range"));
}

TEST_F(GlassPaneCli, InfoShowsCellsPerLevelRecordsAndBytes) {
  const testing::CommandResult r = testing::Gonio({"info", "pane.db", "--json"}, dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  EXPECT_EQ(j["format_version"].number, 2);
  EXPECT_EQ(j["frame"].string, "specular");
  EXPECT_EQ(j["records"].number, 18);  // reflected and transmitted, nine angles
  EXPECT_EQ(j["reflected_records"].number, 9);
  EXPECT_EQ(j["cells"].number, 1);  // the pole cell
  const std::vector<double> levels = j["cells_per_level"].Numbers();
  ASSERT_FALSE(levels.empty());
  EXPECT_EQ(levels.back(), 1);
  EXPECT_EQ(j["bytes"].number, double(std::filesystem::file_size(dir_->File("pane.db"))));
  EXPECT_LT(j["bytes"].number, 100 * 1024);
  const testing::CommandResult text = testing::Gonio({"info", "pane.db"}, dir_->path());
  ASSERT_EQ(text.exit_code, 0) << text.Describe();
  EXPECT_THAT(text.out, HasSubstr("cells/level"));
  EXPECT_THAT(text.out, HasSubstr("18 (9 reflected, 9 transmitted) in 1 cells"));
  std::printf("%s", text.out.c_str());
}

TEST_F(GlassPaneCli, ReadableByAPlainSqliteShell) {
  const std::string shell = "/usr/bin/sqlite3";
  if (!std::filesystem::exists(shell)) GTEST_SKIP() << "no sqlite3 shell installed";
  const testing::CommandResult r = testing::RunCommand(
      {shell, "pane.db",
       "SELECT printf('%.6f', reflectance) FROM albedo WHERE theta_deg = 30 AND bin = 0;"
       "SELECT value FROM meta WHERE key = 'format_version';"
       "SELECT json_array_length(ratio) FROM records LIMIT 1;"},
      dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::CommandResult albedo =
      testing::Gonio({"albedo", "pane.db", "--theta", "30", "--json"}, dir_->path());
  ASSERT_EQ(albedo.exit_code, 0) << albedo.Describe();
  char expected[32];
  std::snprintf(expected, sizeof expected, "%.6f\n",
                testing::ParseJson(albedo.out)["reflectance"].Numbers()[0]);
  EXPECT_THAT(r.out, ::testing::StartsWith(expected));  // the view's sum is gonio's albedo
  EXPECT_THAT(r.out, HasSubstr("\n2\n20\n"));
  std::printf("sqlite3 shell:\n%s", r.out.c_str());
}

}  // namespace
}  // namespace gonio
