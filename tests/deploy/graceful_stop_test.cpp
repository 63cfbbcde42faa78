// Graceful stops (issue 14), with the real binaries: a worker on SIGTERM hands its task back so
// it is re-queued at once (not after the lease) and exits 0; a coordinator on SIGTERM drains,
// leaves a consistent, checkpointed store, exits 0, and a restart on the same store finishes the
// job with the same bytes as an embedded run.
#include <signal.h>

#include <filesystem>
#include <string>

#include "deploy_util.h"
#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

namespace fs = std::filesystem;
using deploy_test::Gonio;
using deploy_test::JobClient;
using deploy_test::StartCoordinatorProcess;
using deploy_test::StartWorkerProcess;
using deploy_test::Trim;
using test_common::TempDir;
using test_common::WaitUntil;

TEST(GracefulStopTest, WorkerHandsItsTaskBackOnSigtermAndExitsZero) {
  TempDir dir("gonio-graceful");
  // A lease far longer than the test: only a hand-back can re-queue the task in time.
  auto coordinator = StartCoordinatorProcess("127.0.0.1:0", dir.File("data"), dir.File("coord"),
                                             {"--lease-seconds", "600"});
  const std::string address = coordinator->WaitForStdoutLine("listening on ");
  auto worker = StartWorkerProcess(address, "leaver", dir.File("w1"));
  // One task far too big to finish during the test (a rough interface, traced ray by ray).
  auto submitted = Gonio({"submit", "rough-interface-1.5", "--theta", "30", "--rays", "50000000",
                          "--coordinator", address});
  ASSERT_EQ(submitted.exit_code, 0) << submitted.Describe();
  const std::string job = Trim(submitted.out);
  JobClient jobs(address);
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(job).tasks_running() == 1; }, 30))
      << worker->Stderr();

  worker->Signal(SIGTERM);
  const auto exit_code = worker->WaitExit(15);
  ASSERT_TRUE(exit_code.has_value()) << "worker still running 15 s after SIGTERM";
  EXPECT_EQ(*exit_code, 0) << worker->Stderr();
  EXPECT_NE(worker->Stderr().find("handed back"), std::string::npos) << worker->Stderr();
  // Re-queued now, 600 s before its lease would have run out.
  proto::JobStatus st = jobs.Get(job);
  EXPECT_EQ(st.state(), proto::RUNNING);
  EXPECT_EQ(st.tasks_running(), 0u);
  EXPECT_NE(coordinator->Stderr().find("handed back by worker"), std::string::npos)
      << coordinator->Stderr();

  // A worker started afterwards leases the same task at once, and the hand-back did not use one
  // of the task's attempts: three more hand-backs (max-attempts is 3) leave the job running.
  for (int i = 0; i < 3; ++i) {
    auto next = StartWorkerProcess(address, "next-" + std::to_string(i),
                                   dir.File("w" + std::to_string(i + 2)));
    ASSERT_TRUE(WaitUntil([&] { return jobs.Get(job).tasks_running() == 1; }, 30))
        << next->Stderr();
    next->Signal(SIGTERM);
    ASSERT_EQ(next->WaitExit(15).value_or(-1), 0) << next->Stderr();
  }
  st = jobs.Get(job);
  EXPECT_EQ(st.state(), proto::RUNNING) << st.error();
  EXPECT_EQ(st.tasks_running(), 0u);
}

TEST(GracefulStopTest, CoordinatorDrainsOnSigtermAndARestartFinishesTheJob) {
  TempDir dir("gonio-graceful");
  const std::string data = dir.File("data");
  const std::string address = "127.0.0.1:" + std::to_string(test_common::FreePort());
  auto coordinator = StartCoordinatorProcess(address, data, dir.File("coord1"),
                                             {"--lease-seconds", "20", "--drain-seconds", "2"});
  coordinator->WaitForStdoutLine("listening on ");
  auto worker = StartWorkerProcess(address, "stayer", dir.File("w"));
  const std::vector<std::string> plan = {
      "--theta", "0,10,20,30,40,50,60,70", "--phi", "0,45,90", "--rays", "3000"};
  // A rough interface, traced ray by ray: a thin film's tasks (one ray tree standing for all
  // its rays) finish in milliseconds, all 24 before the stop.
  std::vector<std::string> submit = {"submit", "rough-interface-1.5", "--coordinator", address};
  submit.insert(submit.end(), plan.begin(), plan.end());
  auto submitted = Gonio(submit);
  ASSERT_EQ(submitted.exit_code, 0) << submitted.Describe();
  const std::string job = Trim(submitted.out);
  JobClient jobs(address);
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(job).tasks_done() >= 3; }, 60)) << worker->Stderr();
  ASSERT_LT(jobs.Get(job).tasks_done(), 24u) << "job finished before the stop; make it longer";

  coordinator->Signal(SIGTERM);
  const auto exit_code = coordinator->WaitExit(20);
  ASSERT_TRUE(exit_code.has_value()) << "coordinator still running 20 s after SIGTERM";
  EXPECT_EQ(*exit_code, 0) << coordinator->Stderr();
  EXPECT_NE(coordinator->Stderr().find("stopped cleanly"), std::string::npos);
  // Consistent and checkpointed: the WAL was folded into the store and truncated.
  auto integrity = test_common::RunCommand(
      {test_common::FindProgram("sqlite3"), data + "/jobs.sqlite", "PRAGMA integrity_check;"});
  EXPECT_EQ(Trim(integrity.out), "ok") << integrity.Describe();
  std::error_code ec;
  const auto wal = fs::file_size(data + "/jobs.sqlite-wal", ec);
  EXPECT_TRUE(ec || wal == 0) << "WAL left with " << wal << " bytes";

  // The worker stayed up (backing off); a coordinator on the same store and address resumes.
  auto restarted =
      StartCoordinatorProcess(address, data, dir.File("coord2"), {"--lease-seconds", "20"});
  restarted->WaitForStdoutLine("listening on ");
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(job).state() == proto::SUCCEEDED; }, 120))
      << jobs.Get(job).error() << worker->Stderr() << restarted->Stderr();
  auto downloaded = Gonio({"download", job, "-o", dir.File("job.db"), "--coordinator", address});
  ASSERT_EQ(downloaded.exit_code, 0) << downloaded.Describe();
  std::vector<std::string> run = {"run", "rough-interface-1.5", "-q", "-o",
                                  dir.File("embedded.db")};
  run.insert(run.end(), plan.begin(), plan.end());
  auto embedded = Gonio(run);
  ASSERT_EQ(embedded.exit_code, 0) << embedded.Describe();
  EXPECT_TRUE(test_common::ReadFile(dir.File("job.db")) ==
              test_common::ReadFile(dir.File("embedded.db")))
      << "the resumed job's database differs from an embedded run's";
}

}  // namespace
}  // namespace gonio
