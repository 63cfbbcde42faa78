// Integration: `gonio design --coordinator` on loopback with two gonio-worker processes (issue
// 29): the grid pass is submitted at once as jobs of one sweep, the BOBYQA steps one job each, and
// the search is the embedded one's to the last digit (each job's database is the embedded run's
// byte for byte, so every residual is).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

TEST(DesignCoordinator, TwoWorkersGiveTheEmbeddedSearchDigitForDigit) {
  testing::TempDir dir;
  const testing::CommandResult target =
      testing::Gonio({"run", "thin-film-310.5", "--theta", "0,15,45,75", "--rays", "50", "--quiet",
                      "-o", "target.db"},
                     dir.path());
  ASSERT_EQ(target.exit_code, 0) << target.Describe();
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  const auto workers = testing::StartWorkers(coordinator, 2, dir);
  const std::vector<std::string> design = {"design",      "thin-film-310.5",
                                           "--vary",      "layers[0].optical_thickness_nm=250:400",
                                           "--target-db", "target.db",
                                           "--grid",      "5",
                                           "--max-local", "6",
                                           "--json"};
  std::vector<std::string> remote = design;
  remote.push_back("--coordinator");
  remote.push_back(coordinator.address);
  const testing::CommandResult r = testing::Gonio(remote, dir.path(), 170);
  ASSERT_EQ(r.exit_code, 0) << r.Describe() << "\ncoordinator:\n" << coordinator.process->Stderr();
  const testing::CommandResult e = testing::Gonio(design, dir.path(), 170);
  ASSERT_EQ(e.exit_code, 0) << e.Describe();
  const testing::Json jr = testing::ParseJson(r.out), je = testing::ParseJson(e.out);
  std::printf("coordinator: %.6f nm, residual %.6g, %g evaluations\n",
              jr["values"]["layers[0].optical_thickness_nm"].number, jr["residual"].number,
              jr["evaluations"].number);
  EXPECT_EQ(r.out, e.out) << "the coordinator's search differs from the embedded one";
  EXPECT_NEAR(jr["values"]["layers[0].optical_thickness_nm"].number, 310.5, 3.0);
  // Every evaluation is a job of the design's one sweep id (and the confirmation run one more);
  // the grid's five were submitted at once: created within less time than the gap before the
  // first BOBYQA step's, which waited for all five to be traced and downloaded.
  const testing::CommandResult list =
      testing::Gonio({"list", "--json", "--coordinator", coordinator.address}, dir.path());
  ASSERT_EQ(list.exit_code, 0) << list.Describe();
  const testing::Json jobs = testing::ParseJson(list.out)["jobs"];
  ASSERT_EQ(double(jobs.array.size()), jr["evaluations"].number + 1);
  std::vector<double> created;
  for (const testing::Json& j : jobs.array) {
    EXPECT_EQ(j["sweep_id"].string, jobs.array[0]["sweep_id"].string);
    // int64 in proto JSON is a string.
    created.push_back(std::stod(j["created_unix_ms"].string));
  }
  EXPECT_THAT(jobs.array[0]["sweep_id"].string, ::testing::StartsWith("s-"));
  std::sort(created.begin(), created.end());
  std::printf("grid submitted within %.0f ms; the first local step %.0f ms later\n",
              created[4] - created[0], created[5] - created[4]);
  EXPECT_LT(created[4] - created[0], created[5] - created[4]);
}

}  // namespace
}  // namespace gonio
