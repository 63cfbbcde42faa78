// `gonio design --target --method surface` through the real binary (issue 29's Must show): a
// paint's top roughness and pigment sphere diameter both recovered within 10% from the readings
// of a run at a point off the search grid's nodes, at a ray count the suite can afford. The
// full-size case is tests/bench's design_readings_bench.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

constexpr double kRms = 2.7, kDiameter = 66;  // the grid's nodes: 2.2 ... 3.8, 55 ... 95
const char* const kRmsField = "layers[0].top.gaussian.rms_height_um";
const char* const kDiameterField = "layers[0].spheres.diameter_um";

// CPU seconds (user + system) of the waited-for children so far.
double ChildrenCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

TEST(DesignPaint, RecoversRoughnessAndSphereDiameterFromItsReadings) {
  testing::TempDir dir;
  const testing::CommandResult made =
      testing::Gonio({"sweep", "paint-rough-3", "--set", std::string(kRmsField) + "=2.7", "--set",
                      std::string(kDiameterField) + "=66", "--theta", "20,45,60,85", "--rays",
                      "2000", "--threads", "2", "--quiet", "-o", "made"},
                     dir.path(), 120);
  ASSERT_EQ(made.exit_code, 0) << made.Describe();
  const testing::CommandResult measured = testing::Gonio(
      {"measure", "made/variant-000.db", "--only", "gloss,multiangle", "--json"}, dir.path());
  ASSERT_EQ(measured.exit_code, 0) << measured.Describe();
  dir.Write("target.json", measured.out);
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = ChildrenCpuSeconds();
  const testing::CommandResult r = testing::Gonio(
      {"design", "paint-rough-3", "--vary", std::string(kRmsField) + "=2:4", "--vary",
       std::string(kDiameterField) + "=50:100", "--target", "@target.json", "--method", "surface",
       "--grid", "5", "--rays", "2000", "--threads", "2", "--json"},
      dir.path(), 600);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu = ChildrenCpuSeconds() - cpu_start;
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const double rms = j["values"][kRmsField].number;
  const double diameter = j["values"][kDiameterField].number;
  std::printf(
      "recovered rms %.4f (true %g, %+.2f%%), diameter %.3f (true %g, %+.2f%%) in %g runs, "
      "%.1f s wall, %.1f CPU s; chi-square per reading %.3g, confirmation %.3g\n",
      rms, kRms, 100 * (rms / kRms - 1), diameter, kDiameter, 100 * (diameter / kDiameter - 1),
      j["evaluations"].number, seconds, cpu, j["residual"].number,
      j["confirmation_residual"].number);
  for (const testing::Json& reading : j["readings"].array) {
    std::printf("  %-22s target %9.4g fitted %9.4g sigma %8.3g\n", reading["name"].string.c_str(),
                reading["target"].number, reading["fitted"].number, reading["sigma"].number);
  }
  EXPECT_EQ(j["method"].string, "surface");
  EXPECT_NEAR(rms, kRms, 0.1 * kRms);
  EXPECT_NEAR(diameter, kDiameter, 0.1 * kDiameter);
  EXPECT_EQ(j["evaluations"].number, 28);  // 25 grid runs, the two-seed pair, the confirmation
  // Under 3 minutes on two cores: the CPU time over two (the wall time on a machine shared with
  // other builds says more about them).
  EXPECT_LT(cpu / 2, 180);
}

TEST(DesignPaint, SurfaceNeedsReadingsAndAGridOfThree) {
  testing::TempDir dir;
  const std::string vary = std::string(kRmsField) + "=2:4";
  for (const auto& [args, expected] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"design", "paint-rough-3", "--vary", vary, "--target-db", "t.db", "--method",
             "surface"},
            "--method surface: goes with --target"},
           {{"design", "paint-rough-3", "--vary", vary, "--target", "{\"gloss\": {\"60\": 3}}",
             "--method", "surface", "--grid", "2"},
            "at least 3"},
           {{"design", "paint-rough-3", "--vary", vary, "--target", "{\"gloss\": {\"60\": 3}}",
             "--method", "simplex"},
            "--method: 'simplex' is not one of search, surface"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_EQ(r.out, "");
    EXPECT_THAT(r.err, ::testing::HasSubstr(expected));
  }
}

}  // namespace
}  // namespace gonio
