// Issue 27, item 4 on real processes on 127.0.0.1: after a 5 s coordinator outage every worker
// leases again within 2 s of the coordinator's return (they took 23-33 s).
#include <signal.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using Clock = std::chrono::steady_clock;

std::unique_ptr<BackgroundProcess> StartCoordinator(const TempDir& dir, const std::string& address,
                                                    const std::string& log) {
  auto c = std::make_unique<BackgroundProcess>(
      std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen", address, "--data-dir",
                               dir.File("data")},
      dir.File(log));
  c->WaitForStdoutLine("listening on ", 60);
  return c;
}

TEST(OutageTest, EveryWorkerLeasesWithinTwoSecondsOfTheCoordinatorsReturn) {
  TempDir dir("gonio-outage");
  const std::string address = "127.0.0.1:" + std::to_string(test_common::FreePort());
  auto coordinator = StartCoordinator(dir, address, "coordinator-1");
  constexpr int kWorkers = 4;
  std::vector<std::unique_ptr<BackgroundProcess>> workers;
  for (int i = 0; i < kWorkers; ++i) {
    const std::string name = "outage-w" + std::to_string(i);
    workers.push_back(std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address, "--threads",
                                 "1", "--name", name},
        dir.File(name)));
  }
  // Many short tasks: the workers are leasing, not tracing, when the coordinator comes back.
  std::string theta;
  for (int i = 0; i < 80; ++i) theta += (i ? "," : "") + std::to_string(i);
  const CommandResult s = RunCommand(
      {BinaryPath("gonio"), "submit", "thin-film-310.5", "--coordinator", address, "--theta", theta,
       "--phi", "0,30,60,90,120,150,180,210,240,270,300,330", "--rays", "50"},
      60);
  ASSERT_EQ(s.exit_code, 0) << s.Describe();
  for (int i = 0; i < kWorkers; ++i) {
    ASSERT_TRUE(coordinator->WaitForStderr("worker_name='outage-w" + std::to_string(i) + "'", 60))
        << "worker " << i << " never leased\n"
        << coordinator->Stderr();
  }
  coordinator->Signal(SIGKILL);
  coordinator->WaitExit(10);
  coordinator.reset();
  std::this_thread::sleep_for(std::chrono::seconds(5));
  coordinator = StartCoordinator(dir, address, "coordinator-2");
  const auto back = Clock::now();
  for (int i = 0; i < kWorkers; ++i) {
    // The attempt log's start line (server/job_attempts.cpp) ends with the lease id.
    const std::string needle = "worker_name='outage-w" + std::to_string(i) + "' lease=";
    const bool leased = coordinator->WaitForStderr(needle, 10);
    const double s = std::chrono::duration<double>(Clock::now() - back).count();
    std::printf("worker %d leased again %.2f s after the coordinator's return\n", i, s);
    EXPECT_TRUE(leased) << coordinator->Stderr();
    EXPECT_LE(s, 2.0) << "worker " << i;
  }
}

}  // namespace
}  // namespace gonio
