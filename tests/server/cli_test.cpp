// gonio-coordinator and gonio-worker as processes: --help/--version, the "listening on" line,
// health over TCP, a job run by a worker process, clean exit on SIGTERM.
#include <signal.h>

#include <thread>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "subprocess.h"
#include "test_util.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kBin = GONIO_BIN_DIR;

TEST(ServerCliTest, HelpAndVersion) {
  for (const char* binary : {"gonio-coordinator", "gonio-worker"}) {
    {
      testing::Subprocess p({kBin + "/" + binary, "--version"});
      ASSERT_TRUE(p.started());
      EXPECT_THAT(p.ReadAll(), HasSubstr(std::string(binary) + " " + GONIO_VERSION));
      EXPECT_EQ(p.Wait(), 0);
    }
    {
      testing::Subprocess p({kBin + "/" + binary, "--help"});
      const std::string help = p.ReadAll();
      EXPECT_THAT(
          help, HasSubstr(std::string(binary) == "gonio-worker" ? "--coordinator" : "--data-dir"));
      EXPECT_EQ(p.Wait(), 0);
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
  testing::Subprocess missing({kBin + "/gonio-coordinator", "--listen", "127.0.0.1:0"});
  EXPECT_NE(missing.Wait(), 0);  // --data-dir is required
}

TEST(ServerCliTest, CoordinatorAndWorkerProcessesRunAJob) {
  testing::ScratchDir dir;
  testing::Subprocess coordinator({kBin + "/gonio-coordinator", "--listen", "127.0.0.1:0",
                                   "--data-dir", dir.path(), "--lease-seconds", "5"});
  ASSERT_TRUE(coordinator.started());
  std::optional<std::string> line = coordinator.ReadLine(20);
  ASSERT_TRUE(line.has_value());
  ASSERT_THAT(*line, StartsWith("listening on 127.0.0.1:"));
  const std::string address = line->substr(std::string("listening on ").size());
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

  testing::Subprocess worker(
      {kBin + "/gonio-worker", "--coordinator", address, "--threads", "1", "--name", "cli"});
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
  EXPECT_EQ(worker.Wait(10), 0);
  // An idle client process only answers the server's shutdown GOAWAY/ping at gRPC's 5 s backup
  // poll, which would hold the coordinator's graceful shutdown that long; hang up first.
  jobs.reset();
  channel.reset();
  coordinator.Signal(SIGTERM);
  EXPECT_EQ(coordinator.Wait(10), 0);
}

}  // namespace
}  // namespace gonio
