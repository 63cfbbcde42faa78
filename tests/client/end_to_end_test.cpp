// Integration: the service end to end on loopback. A coordinator and two gonio-worker processes;
// `gonio submit`, `gonio watch`, `gonio download`; the downloaded database must give the same
// albedo, bit for bit (as identical %.17g JSON), as the embedded `gonio run` of the same material,
// plan and seed. Also: status, list and workers --json parse and agree with the job.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

TEST(EndToEnd, DistributedJobMatchesEmbeddedRunBitForBit) {
  testing::TempDir dir;
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  const auto workers = testing::StartWorkers(coordinator, 2, dir);
  const std::vector<std::string> remote = {"--coordinator", coordinator.address};
  auto with_remote = [&](std::vector<std::string> args) {
    args.insert(args.end(), remote.begin(), remote.end());
    return args;
  };

  const testing::CommandResult submit = testing::Gonio(
      with_remote({"submit", "thin-film-310.5", "--theta", "0,30,60", "--json"}), dir.path());
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  const std::string job = testing::ParseJson(submit.out)["job_id"].string;
  ASSERT_FALSE(job.empty()) << submit.out;

  const testing::CommandResult watch = testing::Gonio(with_remote({"watch", job}), dir.path());
  ASSERT_EQ(watch.exit_code, 0) << watch.Describe() << "\ncoordinator:\n"
                                << coordinator.process->Stderr();
  EXPECT_THAT(watch.out, HasSubstr("SUCCEEDED"));
  EXPECT_THAT(watch.err, HasSubstr("3/3 tasks"));  // the progress bar reached the end

  const testing::CommandResult download =
      testing::Gonio(with_remote({"download", job, "-o", "d.db"}), dir.path());
  ASSERT_EQ(download.exit_code, 0) << download.Describe();
  EXPECT_THAT(download.out, HasSubstr("wrote d.db ("));

  const testing::CommandResult run =
      testing::Gonio({"run", "thin-film-310.5", "--theta", "0,30,60", "-o", "e.db"}, dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();

  for (const char* theta : {"0", "30", "60"}) {
    SCOPED_TRACE(std::string("theta ") + theta);
    const testing::CommandResult d =
        testing::Gonio({"albedo", "d.db", "--theta", theta, "--json"}, dir.path());
    const testing::CommandResult e =
        testing::Gonio({"albedo", "e.db", "--theta", theta, "--json"}, dir.path());
    ASSERT_EQ(d.exit_code, 0) << d.Describe();
    ASSERT_EQ(e.exit_code, 0) << e.Describe();
    EXPECT_EQ(d.out, e.out);
    const testing::Json j = testing::ParseJson(d.out);
    ASSERT_EQ(j["reflectance"].Numbers().size(), 20u);
    for (double r : j["reflectance"].Numbers()) {
      EXPECT_GT(r, 0.0);
      EXPECT_LT(r, 1.0);
    }
  }

  // info agrees with the plan.
  const testing::CommandResult info = testing::Gonio({"info", "d.db", "--json"}, dir.path());
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  const testing::Json i = testing::ParseJson(info.out);
  EXPECT_EQ(i["material"].string, "thin-film-310.5");
  EXPECT_EQ(i["wavelengths_nm"].Numbers().size(), 20u);
  ASSERT_EQ(i["incident"].array.size(), 3u);
  EXPECT_EQ(i["incident"].array[1]["theta_deg"].number, 30.0);
  EXPECT_GT(i["records"].number, 0.0);

  // Listings parse and agree with the job.
  const testing::CommandResult status =
      testing::Gonio(with_remote({"status", job, "--json"}), dir.path());
  ASSERT_EQ(status.exit_code, 0) << status.Describe();
  const testing::Json s = testing::ParseJson(status.out);
  EXPECT_EQ(s["job_id"].string, job);
  EXPECT_EQ(s["state"].string, "SUCCEEDED");
  EXPECT_EQ(s["tasks_total"].number, 3.0);
  EXPECT_EQ(s["tasks_done"].number, 3.0);

  const testing::CommandResult list = testing::Gonio(with_remote({"list", "--json"}), dir.path());
  ASSERT_EQ(list.exit_code, 0) << list.Describe();
  const testing::Json l = testing::ParseJson(list.out);
  ASSERT_EQ(l["jobs"].array.size(), 1u);
  EXPECT_EQ(l["jobs"].array[0]["job_id"].string, job);

  const testing::CommandResult ws = testing::Gonio(with_remote({"workers", "--json"}), dir.path());
  ASSERT_EQ(ws.exit_code, 0) << ws.Describe();
  const testing::Json w = testing::ParseJson(ws.out);
  ASSERT_EQ(w["workers"].array.size(), 2u);
  double completed = 0;
  for (const testing::Json& worker : w["workers"].array) {
    EXPECT_EQ(worker["threads"].number, 1.0);
    // uint64 is a string in protobuf's JSON mapping.
    completed += std::stod(worker["tasks_completed"].string);
  }
  EXPECT_GE(completed, 3.0);  // more only if a lease expired and a task ran twice

  // Readable forms work too.
  for (const char* cmd : {"list", "workers"}) {
    const testing::CommandResult r = testing::Gonio(with_remote({cmd}), dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
  }
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"info", "d.db"},
           {"albedo", "d.db", "--theta", "30"},
           {"eval", "d.db", "--in", "30,0", "--out", "30,180", "--json"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
  }
}

// A job that ends any other way than SUCCEEDED makes `gonio watch` fail, with the state.
TEST(EndToEnd, WatchOfCancelledJobFails) {
  testing::TempDir dir;
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  // No workers: the job stays QUEUED until cancelled.
  const testing::CommandResult submit = testing::Gonio(
      {"submit", "glass-pane", "--rays", "16", "--coordinator", coordinator.address}, dir.path());
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  std::string job = submit.out;
  while (!job.empty() && std::isspace(static_cast<unsigned char>(job.back()))) job.pop_back();
  const testing::CommandResult cancel =
      testing::Gonio({"cancel", job, "--json", "--coordinator", coordinator.address}, dir.path());
  ASSERT_EQ(cancel.exit_code, 0) << cancel.Describe();
  EXPECT_EQ(testing::ParseJson(cancel.out)["state"].string, "CANCELLED");
  const testing::CommandResult watch =
      testing::Gonio({"watch", job, "--coordinator", coordinator.address}, dir.path(), 60);
  EXPECT_EQ(watch.exit_code, 1) << watch.Describe();
  EXPECT_THAT(watch.err, HasSubstr("gonio: job " + job + " CANCELLED")) << watch.Describe();
  const testing::CommandResult download = testing::Gonio(
      {"download", job, "-o", "c.db", "--coordinator", coordinator.address}, dir.path(), 60);
  EXPECT_NE(download.exit_code, 0) << download.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir.File("c.db")));
}

}  // namespace
}  // namespace gonio
