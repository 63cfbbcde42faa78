// gonio-coordinator and gonio-worker as processes: --help/--version, the "listening on" line,
// health over TCP, a job run by a worker process, clean exit on SIGTERM.
#include <signal.h>

#include <cctype>
#include <string>
#include <thread>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "process.h"
#include "test_util.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kBin = GONIO_BIN_DIR;

TEST(ServerCliTest, HelpAndVersion) {
  for (const char* binary : {"gonio-coordinator", "gonio-worker"}) {
    {
      const test_common::CommandResult r =
          test_common::RunCommand({kBin + "/" + binary, "--version"});
      EXPECT_THAT(r.out, HasSubstr(std::string(binary) + " " + GONIO_VERSION));
      EXPECT_EQ(r.exit_code, 0) << r.Describe();
    }
    {
      const test_common::CommandResult r = test_common::RunCommand({kBin + "/" + binary, "--help"});
      const std::string& help = r.out;
      EXPECT_THAT(
          help, HasSubstr(std::string(binary) == "gonio-worker" ? "--coordinator" : "--data-dir"));
      EXPECT_EQ(r.exit_code, 0) << r.Describe();
      if (std::string(binary) == "gonio-coordinator") {
        // Issue 30, first day: every listening flag says that port 0 picks a free port.
        for (const char* flag : {"--listen ", "--metrics-listen ", "--http-listen "}) {
          const size_t at = help.find(std::string("  ") + flag);
          ASSERT_NE(at, std::string::npos) << flag << "\n" << help;
          EXPECT_THAT(help.substr(at, help.find("\n  -", at + 3) - at), HasSubstr("port 0 picks"))
              << flag;
        }
      }
    }
  }
  const test_common::CommandResult missing =
      test_common::RunCommand({kBin + "/gonio-coordinator", "--listen", "127.0.0.1:0"});
  EXPECT_NE(missing.exit_code, 0) << missing.Describe();  // --data-dir is required
}

TEST(ServerCliTest, CoordinatorAndWorkerProcessesRunAJob) {
  test_common::TempDir dir;
  test_common::BackgroundProcess coordinator(
      {kBin + "/gonio-coordinator", "--listen", "127.0.0.1:0", "--data-dir", dir.path(),
       "--lease-seconds", "5"},
      dir.File("coordinator"));
  std::string address = coordinator.WaitForStdoutLine("listening on ", 20);
  while (!address.empty() && std::isspace(static_cast<unsigned char>(address.back()))) {
    address.pop_back();
  }
  ASSERT_THAT(address, StartsWith("127.0.0.1:"));
  EXPECT_NE(address, "127.0.0.1:0");

  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  {
    auto health = grpc::health::v1::Health::NewStub(channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(&ctx, grpc::health::v1::HealthCheckRequest(), &resp).ok());
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  }
  auto jobs = proto::JobService::NewStub(channel);
  proto::SubmitRequest req;
  *req.mutable_material() = testing::FilmMaterial();
  *req.mutable_plan() = testing::SmallPlan();
  req.mutable_plan()->set_rays(200);
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(jobs->Submit(&ctx, req, &submitted).ok());
  }

  test_common::BackgroundProcess worker(
      {kBin + "/gonio-worker", "--coordinator", address, "--threads", "1", "--name", "cli"},
      dir.File("worker"));
  proto::JobStatus st;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    grpc::ClientContext ctx;
    proto::GetJobRequest get;
    get.set_job_id(submitted.job_id());
    ASSERT_TRUE(jobs->Get(&ctx, get, &st).ok());
  } while (st.state() != proto::SUCCEEDED && st.state() != proto::FAILED &&
           std::chrono::steady_clock::now() < give_up);
  EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  {
    grpc::ClientContext ctx;
    proto::ListWorkersResponse listed;
    ASSERT_TRUE(jobs->ListWorkers(&ctx, proto::ListWorkersRequest(), &listed).ok());
    ASSERT_EQ(listed.workers_size(), 1);
    EXPECT_EQ(listed.workers(0).name(), "cli");
    EXPECT_EQ(listed.workers(0).threads(), 1u);
    EXPECT_EQ(listed.workers(0).tasks_completed(), 3u);
  }

  worker.Signal(SIGTERM);
  EXPECT_EQ(worker.WaitExit(10), 0) << worker.Stderr();
  // An idle client process only answers the server's shutdown GOAWAY/ping at gRPC's 5 s backup
  // poll, which would hold the coordinator's graceful shutdown that long; hang up first.
  jobs.reset();
  channel.reset();
  coordinator.Signal(SIGTERM);
  EXPECT_EQ(coordinator.WaitExit(10), 0) << coordinator.Stderr();
}

}  // namespace
}  // namespace gonio
