// `gonio design` through the real binary: the optical thickness of thin-film-310.5 recovered from
// its own database (issue 29's Must show), and bad input refused before anything runs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "cli_process.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

TEST(DesignCli, RecoversAThinFilmsOpticalThickness) {
  testing::TempDir dir;
  const testing::CommandResult target =
      testing::Gonio({"run", "thin-film-310.5", "--theta", "0,15,45,75", "--rays", "50", "--quiet",
                      "-o", "target.db"},
                     dir.path());
  ASSERT_EQ(target.exit_code, 0) << target.Describe();
  const testing::CommandResult r = testing::Gonio(
      {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=250:400",
       "--target-db", "target.db", "--json", "--threads", "2"},
      dir.path(), 170);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const double t = j["values"]["layers[0].optical_thickness_nm"].number;
  std::printf("recovered %.3f nm in %g evaluations, residual %.3g (confirmation %.3g)\n", t,
              j["evaluations"].number, j["residual"].number, j["confirmation_residual"].number);
  EXPECT_NEAR(t, 310.5, 3.0);
  EXPECT_LT(j["residual"].number, 0.02);  // 0.0036 at 310.46 nm
  EXPECT_GT(j["evaluations"].number, 9);
}

// --target: thin-film-310.5's optical thickness back from its own instrument readings (the JSON
// of gonio measure --json of a run at 310.5 nm), every evaluation a run of theta 20, 45, 60, 85
// with the target's rays and seed. (The two-parameter paint case is tests/bench's
// design_readings_bench: at ray counts the suite can afford it does not recover, see there.)
TEST(DesignCli, RecoversAThinFilmFromItsReadings) {
  testing::TempDir dir;
  const testing::CommandResult made =
      testing::Gonio({"run", "thin-film-310.5", "--theta", "20,45,60,85", "--rays", "50",
                      "--threads", "2", "--quiet", "-o", "film.db"},
                     dir.path());
  ASSERT_EQ(made.exit_code, 0) << made.Describe();
  const testing::CommandResult measured = testing::Gonio(
      {"measure", "film.db", "--only", "gloss,multiangle", "--samples", "16384", "--json"},
      dir.path());
  ASSERT_EQ(measured.exit_code, 0) << measured.Describe();
  dir.Write("target.json", measured.out);
  const auto start = std::chrono::steady_clock::now();
  const testing::CommandResult r = testing::Gonio(
      {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=250:400", "--target",
       "@target.json", "--rays", "50", "--threads", "2", "--json"},
      dir.path(), 170);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const double t = j["values"]["layers[0].optical_thickness_nm"].number;
  std::printf(
      "recovered %.3f nm in %g evaluations, %.1f s; residual %.4g (colour %.4g, gloss %.4g), "
      "confirmation %.4g\n",
      t, j["evaluations"].number, seconds, j["residual"].number, j["colour_residual"].number,
      j["gloss_residual"].number, j["confirmation_residual"].number);
  EXPECT_NEAR(t, 310.5, 3.0);            // 310.56 in 17 evaluations
  EXPECT_LT(j["residual"].number, 0.2);  // 0.044
  EXPECT_GT(j["evaluations"].number, 9);
}

TEST(DesignCli, BadTargetReadingsAreAClearError) {
  testing::TempDir dir;
  const std::string vary = "layers[0].top.gaussian.rms_height_um=1:6";
  struct Case {
    std::string target, expected;
  };
  for (const Case& c :
       std::vector<Case>{{"{\"gloss\": null, \"multiangle\": null}", "target: no readings"},
                         {"{}", "target: no readings"},
                         {"{\"glos\": {\"20\": 50}}", "target: unknown key 'glos'"},
                         {"{\"gloss\": {\"30\": 50}}", "target.gloss: unknown key '30'"},
                         {"{\"gloss\": {\"20\": \"high\"}}", "target.gloss.20: expected a number"},
                         {"{\"multiangle\": {\"aspecular_deg\": [15, 45], \"lab\": [[50, 1, 2]]}}",
                          "target.multiangle.lab: 1 colours for 2 aspecular angles"},
                         {"{\"multiangle\": {\"aspecular_deg\": [15], \"lab\": [[50, 1]]}}",
                          "target.multiangle.lab[0]: expected [L, a, b]"},
                         {"{\"multiangle\": {\"aspecular_deg\": [33], \"lab\": [[50, 1, 2]]}}",
                          "target.multiangle.aspecular_deg[0]: 33 is not one of"},
                         {"{\"multiangle\": {\"aspecular_deg\": [15], \"lab\": [[50, 1, 2]], "
                          "\"observer\": \"5\"}}",
                          "target.multiangle.observer"},
                         {"[1, 2]", "expected a JSON object"},
                         {"gloss 20", "target: not JSON"},
                         {"@absent.json", "cannot read the file"}}) {
    const testing::CommandResult r = testing::Gonio(
        {"design", "paint-rough-3", "--vary", vary, "--target", c.target, "--rays", "10"},
        dir.path());
    EXPECT_NE(r.exit_code, 0) << c.target << "\n" << r.Describe();
    EXPECT_EQ(r.out, "") << c.target;
    EXPECT_THAT(r.err, HasSubstr(c.expected)) << c.target;
  }
  // Both targets, neither, and plan flags with --target-db.
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"design", "paint-rough-3", "--vary", vary, "--target", "{}", "--target-db", "t.db"},
           {"design", "paint-rough-3", "--vary", vary},
           {"design", "paint-rough-3", "--vary", vary, "--target-db", "t.db", "--rays", "10"},
           {"design", "paint-rough-3", "--vary", vary, "--target", "{\"gloss\": {\"20\": 5}}",
            "--theta", "30"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(r.err.empty());
  }
}

TEST(DesignCli, BadInputIsAClearError) {
  testing::TempDir dir;
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thicknes_nm=250:400",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=400:250",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=-5:400",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=250:400",
            "--target-db", "absent.db"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_EQ(r.out, "");
  }
  const testing::CommandResult near =
      testing::Gonio({"design", "thin-film-310.5", "--vary",
                      "layers[0].optical_thicknes_nm=250:400", "--target-db", "t.db"},
                     dir.path());
  EXPECT_THAT(near.err, HasSubstr("nearest: layers[0].optical_thickness_nm"));
  const testing::CommandResult empty =
      testing::Gonio({"design", "thin-film-310.5", "--vary",
                      "layers[0].optical_thickness_nm=400:250", "--target-db", "t.db"},
                     dir.path());
  EXPECT_THAT(empty.err, HasSubstr("empty range"));
}

}  // namespace
}  // namespace gonio
