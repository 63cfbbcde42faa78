// Issue 13's coordinator bugs that need real processes on 127.0.0.1:
//   B1  one small Submit made the coordinator allocate gigabytes (its RSS stays under 200 MB now)
//   B4/B5  SIGTERM of the coordinator, then a downtime longer than a lease: the worker's
//          finished result is kept, sent again and accepted, using no second attempt
//   B8  `gonio watch` gave up before its reconnect window was over
#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "gmock/gmock.h"
#include "gonio/proto/material_io.h"
#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "process.h"
#include "sql_util.h"

namespace gonio {
namespace {

using gonio::testing::SqlInt;
using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::TempDir;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

// gonio-coordinator on 127.0.0.1:port (0: any), under a 2 GB address-space ulimit so a
// regression cannot take the machine's memory; the returned address is the one it printed.
std::unique_ptr<BackgroundProcess> StartCoordinator(const std::string& dir, int port,
                                                    std::vector<std::string> extra,
                                                    std::string* address) {
#ifdef __SANITIZE_ADDRESS__
  // AddressSanitizer reserves terabytes of address space for its shadow memory, so under
  // deploy/sanitize.sh the limit would stop the coordinator from starting; the RSS check stays.
  const char* limit = "exec \"$0\" \"$@\"";
#else
  const char* limit = "ulimit -v 2000000 && exec \"$0\" \"$@\"";
#endif
  std::vector<std::string> argv = {"/bin/sh",    "-c",
                                   limit,        BinaryPath("gonio-coordinator"),
                                   "--listen",   "127.0.0.1:" + std::to_string(port),
                                   "--data-dir", dir};
  argv.insert(argv.end(), extra.begin(), extra.end());
  auto p = std::make_unique<BackgroundProcess>(argv, dir + "-coordinator");
  *address = p->WaitForStdoutLine("listening on ", 30);
  return p;
}

int64_t StatusKb(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stoll(line.substr(field.size() + 1));
  }
  return -1;
}

proto::Material Preset(const std::string& name) {
  absl::StatusOr<proto::Material> m =
      proto::LoadMaterialFile(test_common::SourcePath("client/presets/" + name + ".textproto"));
  EXPECT_TRUE(m.ok()) << m.status();
  return m.value_or(proto::Material());
}

std::string Submit(proto::JobService::Stub& jobs, const proto::Material& m,
                   const proto::SamplingPlan& plan) {
  grpc::ClientContext ctx;
  proto::SubmitRequest req;
  *req.mutable_material() = m;
  *req.mutable_plan() = plan;
  proto::SubmitResponse resp;
  const grpc::Status s = jobs.Submit(&ctx, req, &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return resp.job_id();
}

proto::JobStatus Get(proto::JobService::Stub& jobs, const std::string& id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  proto::GetJobRequest req;
  req.set_job_id(id);
  proto::JobStatus st;
  jobs.Get(&ctx, req, &st);
  return st;
}

// B1: 32768 theta x 65536 phi, a 786 KB request, wrapped the direction count negative; the
// coordinator then grew past a gigabyte. Now it refuses at once and stays small.
TEST(HardenProcessTest, B1AHugePlanIsRefusedWithinBoundedMemory) {
  TempDir dir("gonio-harden-b1");
  std::string address;
  // The plan is 786 KB: past the default --max-plan-bytes (issue 27), which would refuse it
  // before the direction count this test is about.
  auto coordinator =
      StartCoordinator(dir.File("data"), 0, {"--max-plan-bytes", "67108864"}, &address);
  auto jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  proto::SubmitRequest req;
  *req.mutable_material() = Preset("thin-film-218.5");
  for (int i = 0; i < 32768; ++i) req.mutable_plan()->add_theta_deg(89.0 * i / 32768);
  for (int j = 0; j < 65536; ++j) req.mutable_plan()->add_phi_deg(-360.0 + 720.0 * j / 65536);
  EXPECT_LT(req.ByteSizeLong(), 800u << 10);
  for (int round = 0; round < 3; ++round) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    proto::SubmitResponse resp;
    const grpc::Status s = jobs->Submit(&ctx, req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_THAT(s.error_message(),
                StartsWith("plan.theta_deg: at most 100000 incident directions"));
  }
  const int64_t peak_kb = StatusKb(coordinator->pid(), "VmHWM");
  std::printf("coordinator peak RSS after 3 refused 2^31-direction submits: %.1f MB\n",
              peak_kb / 1024.0);
  EXPECT_GT(peak_kb, 0);
  EXPECT_LT(peak_kb, 200 * 1024);
  EXPECT_TRUE(coordinator->running());
}

// B4 + B5: the coordinator is stopped with SIGTERM while a worker traces, and stays down for
// longer than a lease. The worker keeps its finished result, sends it again with backoff, and
// the restarted coordinator (which gave the lease its downtime back) accepts it: the job
// succeeds on the first attempt of its task.
TEST(HardenProcessTest, B4B5FinishedWorkSurvivesSigtermAndADowntimeLongerThanALease) {
  TempDir dir("gonio-harden-b45");
  const std::string data = dir.File("data");
  std::string address;
  const std::vector<std::string> flags = {"--lease-seconds", "2", "--drain-seconds", "2"};
  auto coordinator = StartCoordinator(data, 0, flags, &address);
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  auto jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  proto::SamplingPlan plan;
  plan.add_theta_deg(30);
  plan.set_rays(200000);
  plan.set_wavelengths(4);
  const std::string job = Submit(*jobs, Preset("rough-interface-1.5"), plan);
  BackgroundProcess worker(
      {BinaryPath("gonio-worker"), "--coordinator", address, "--threads", "1", "--name", "keeper"},
      dir.File("worker"));
  ASSERT_TRUE(test_common::WaitUntil([&] { return Get(*jobs, job).tasks_running() == 1; }, 30));
  coordinator->Signal(SIGTERM);
  EXPECT_EQ(coordinator->WaitExit(30), std::optional<int>(0)) << coordinator->Stderr();
  // Down for longer than the 2 s lease; the worker finishes tracing meanwhile.
  ASSERT_TRUE(worker.WaitForStderr("retrying", 30)) << worker.Stderr();
  std::this_thread::sleep_for(std::chrono::seconds(5));
  coordinator = StartCoordinator(data, port, flags, &address);
  jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  ASSERT_TRUE(
      test_common::WaitUntil([&] { return Get(*jobs, job).state() == proto::SUCCEEDED; }, 60))
      << Get(*jobs, job).error() << "\n"
      << worker.Stderr();
  EXPECT_THAT(coordinator->Stderr(), HasSubstr("extended 1 live lease(s)"));
  worker.Signal(SIGTERM);
  worker.WaitExit(30);
  coordinator->Signal(SIGTERM);
  coordinator->WaitExit(30);
  EXPECT_EQ(SqlInt(data + "/jobs.sqlite",
                   "SELECT attempts FROM tasks WHERE job_id = '" + job + "' AND idx = 0"),
            1)
      << worker.Stderr();
  EXPECT_THAT(worker.Stderr(), HasSubstr("done:"));
}

// B8: `gonio watch` keeps trying for the whole of its reconnect window, here 30 s (it gave up at
// 25 s on 294709b). Measured from the coordinator's death to the watch's exit, with no restart,
// so a slow restart on a loaded machine cannot eat the window's margin.
TEST(HardenProcessTest, B8WatchGivesUpOnlyAtTheEndOfItsReconnectWindow) {
  TempDir dir("gonio-harden-b8a");
  const std::string data = dir.File("data");
  std::string address;
  auto coordinator = StartCoordinator(data, 0, {}, &address);
  auto jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  const std::string job = Submit(*jobs, Preset("thin-film-218.5"), plan);  // no worker: QUEUED
  BackgroundProcess watch(
      {BinaryPath("gonio"), "watch", job, "--coordinator", address, "--reconnect-for", "30"},
      dir.File("watch"));
  // Issue 27: without --reconnect-for the window is 600 s, not a fixed 30 s.
  BackgroundProcess patient({BinaryPath("gonio"), "watch", job, "--coordinator", address},
                            dir.File("patient"));
  ASSERT_TRUE(test_common::WaitUntil(
      [&] {
        return (watch.Stdout() + watch.Stderr()).find("QUEUED") != std::string::npos &&
               (patient.Stdout() + patient.Stderr()).find("QUEUED") != std::string::npos;
      },
      20))
      << watch.Stdout() << watch.Stderr();
  coordinator->Signal(SIGKILL);
  ASSERT_TRUE(coordinator->WaitExit(10).has_value());
  const auto lost = std::chrono::steady_clock::now();
  const std::optional<int> code = watch.WaitExit(60);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - lost).count();
  ASSERT_TRUE(code.has_value());
  EXPECT_NE(*code, 0);
  EXPECT_THAT(watch.Stderr(), HasSubstr("lost the coordinator"));
  EXPECT_GE(seconds, 29.5) << watch.Stderr();  // the whole 30 s window, less timer slack
  EXPECT_LE(seconds, 45.0) << watch.Stderr();  // and not much more
  std::printf("watch gave up %.1f s after the coordinator died (window 30 s)\n", seconds);
  EXPECT_TRUE(patient.running()) << "the default window is 600 s: " << patient.Stderr();
  std::printf("a watch with the default window still waits %.1f s after\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - lost).count());
}

// B8: `gonio watch` follows a job across a coordinator outage and reports the job's end. The
// outage is a third of the window, so a restart slowed by a loaded machine still fits in it.
TEST(HardenProcessTest, B8WatchFollowsTheJobAcrossACoordinatorOutage) {
  TempDir dir("gonio-harden-b8b");
  const std::string data = dir.File("data");
  std::string address;
  auto coordinator = StartCoordinator(data, 0, {}, &address);
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  auto jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  const std::string job = Submit(*jobs, Preset("thin-film-218.5"), plan);  // no worker: QUEUED
  BackgroundProcess watch({BinaryPath("gonio"), "watch", job, "--coordinator", address},
                          dir.File("watch"));
  ASSERT_TRUE(test_common::WaitUntil(
      [&] { return (watch.Stdout() + watch.Stderr()).find("QUEUED") != std::string::npos; }, 20))
      << watch.Stdout() << watch.Stderr();
  coordinator->Signal(SIGKILL);
  ASSERT_TRUE(coordinator->WaitExit(10).has_value());
  const auto lost = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::seconds(10));
  ASSERT_TRUE(watch.running()) << watch.Stdout() << watch.Stderr();
  coordinator = StartCoordinator(data, port, {}, &address);
  jobs =
      proto::JobService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  {
    grpc::ClientContext ctx;
    proto::CancelJobRequest req;
    req.set_job_id(job);
    proto::JobStatus st;
    ctx.set_wait_for_ready(true);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    const grpc::Status s = jobs->Cancel(&ctx, req, &st);
    ASSERT_TRUE(s.ok()) << s.error_message() << "\n" << coordinator->Stderr();
  }
  const std::optional<int> code = watch.WaitExit(30);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - lost).count();
  ASSERT_TRUE(code.has_value());
  EXPECT_NE(*code, 0);  // exit 0 only if it succeeded
  const std::string said = watch.Stdout() + watch.Stderr();
  EXPECT_THAT(said, HasSubstr("CANCELLED"));
  EXPECT_THAT(said, Not(HasSubstr("lost the coordinator")));
  std::printf("watch followed the job across a %.1f s outage\n", seconds);
}

}  // namespace
}  // namespace gonio
