// Integration: `gonio sweep --coordinator` on loopback with two gonio-worker processes gives the
// embedded sweep's databases byte for byte, as jobs of one sweep id.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

std::string Bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(SweepCoordinator, TwoWorkersGiveTheEmbeddedDatabasesByteForByte) {
  testing::TempDir dir;
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  const auto workers = testing::StartWorkers(coordinator, 2, dir);
  const std::vector<std::string> sweep = {"sweep",   "thin-film-310.5",
                                          "--set",   "layers[0].optical_thickness_nm=250,310.5,370",
                                          "--theta", "0,30",
                                          "--rays",  "200",
                                          "--quiet"};
  std::vector<std::string> remote = sweep;
  for (const char* a : {"--coordinator", "", "-o", "remote"}) remote.push_back(a);
  remote[remote.size() - 3] = coordinator.address;
  const testing::CommandResult r = testing::Gonio(remote, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe() << "\ncoordinator:\n" << coordinator.process->Stderr();
  // The jobs are one sweep: its id in sweep.json, on each job, and in gonio status.
  const std::string sweep_id =
      testing::ParseJson(Bytes(dir.File("remote/sweep.json")))["sweep_id"].string;
  EXPECT_THAT(sweep_id, ::testing::StartsWith("s-"));
  const testing::CommandResult list =
      testing::Gonio({"list", "--json", "--coordinator", coordinator.address}, dir.path());
  ASSERT_EQ(list.exit_code, 0) << list.Describe();
  const testing::Json jobs = testing::ParseJson(list.out)["jobs"];
  ASSERT_EQ(jobs.array.size(), 3u);
  for (const testing::Json& j : jobs.array) EXPECT_EQ(j["sweep_id"].string, sweep_id);
  const testing::CommandResult status = testing::Gonio(
      {"status", jobs.array[0]["job_id"].string, "--coordinator", coordinator.address}, dir.path());
  EXPECT_THAT(status.out, ::testing::HasSubstr("sweep     " + sweep_id));
  std::vector<std::string> local = sweep;
  local.push_back("-o");
  local.push_back("local");
  const testing::CommandResult e = testing::Gonio(local, dir.path());
  ASSERT_EQ(e.exit_code, 0) << e.Describe();
  for (const char* db : {"variant-000.db", "variant-001.db", "variant-002.db"}) {
    const std::string a = Bytes(dir.File(std::string("remote/") + db));
    const std::string b = Bytes(dir.File(std::string("local/") + db));
    EXPECT_FALSE(a.empty()) << db;
    EXPECT_TRUE(a == b) << db << ": the coordinator's database differs from the embedded one";
  }
}

}  // namespace
}  // namespace gonio
