// Issue 27, isolation: on a farm many people share, a client sees, watches, downloads, queries
// and reads the logs of its own jobs only (and of the names it shares a tokens-file group with);
// an admin sees everything. Real gonio-coordinator (tokens, dashboard), gonio-worker and gonio
// processes on 127.0.0.1; each attack is tried over gRPC, the CLI and the dashboard's JSON API.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using test_common::WaitUntil;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kAlice[] = "alice-token-0123456789abcdef";
constexpr char kBob[] = "bob-token-0123456789abcdef";
constexpr char kCarol[] = "carol-token-0123456789abcdef";  // shares group optics with alice
constexpr char kRoot[] = "root-token-0123456789abcdef";
constexpr char kWorker[] = "worker-token-0123456789abcdef";

class IsolationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>("gonio-isolation");
    test_common::WriteFile(dir_->File("tokens"), std::string(kAlice) + " client alice optics\n" +
                                                     kBob + " client bob\n" + kCarol +
                                                     " client carol optics,lab\n" + kRoot +
                                                     " admin root\n" + kWorker + " worker w1\n");
    coordinator_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                                 "--http-listen", "127.0.0.1:0", "--data-dir", dir_->File("data"),
                                 "--tokens", dir_->File("tokens")},
        dir_->File("coordinator"));
    address_ = coordinator_->WaitForStdoutLine("listening on ", 60);
    const std::string web = coordinator_->WaitForStdoutLine("dashboard on ", 60);
    web_port_ = std::stoi(web.substr(web.rfind(':') + 1));
  }

  CommandResult Gonio(std::vector<std::string> args, const char* token) {
    args.insert(args.begin(), BinaryPath("gonio"));
    args.push_back("--coordinator");
    args.push_back(address_);
    return RunCommand(args, 120, {std::string("GONIO_TOKEN=") + token});
  }

  std::string Submit(const char* token) {
    const CommandResult r =
        Gonio({"submit", "thin-film-310.5", "--theta", "0", "--rays", "200"}, token);
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    std::string id = r.out;
    while (!id.empty() && (id.back() == '\n' || id.back() == ' ')) id.pop_back();
    return id;
  }

  std::shared_ptr<grpc::Channel> Channel() {
    return grpc::CreateChannel(address_, grpc::experimental::LocalCredentials(LOCAL_TCP));
  }
  static void As(grpc::ClientContext& ctx, const char* token) {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    ctx.AddMetadata("authorization", std::string("Bearer ") + token);
  }

  httplib::Result Web(const std::string& path, const char* token) {
    httplib::Client c("127.0.0.1", web_port_);
    c.set_read_timeout(60);
    return c.Get(path.c_str(), {{"Authorization", std::string("Bearer ") + token}});
  }

  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<BackgroundProcess> coordinator_;
  std::string address_;
  int web_port_ = 0;
};

// Bob, another client, cannot list, status, watch, download, query, read the logs of or see the
// detail of alice's job, over gRPC, the CLI or the dashboard; carol (alice's group) sees it but
// cannot cancel it; root (admin) sees and does everything.
TEST_F(IsolationTest, AClientSeesOnlyItsOwnAndItsGroupsJobs) {
  test_common::WriteFile(dir_->File("worker.token"), std::string(kWorker) + "\n");
  BackgroundProcess worker({BinaryPath("gonio-worker"), "--coordinator", address_, "--threads", "1",
                            "--name", "w1", "--token-file", dir_->File("worker.token")},
                           dir_->File("worker"));
  const std::string job = Submit(kAlice);
  const std::string bobs = Submit(kBob);
  ASSERT_FALSE(job.empty());
  ASSERT_FALSE(bobs.empty());
  CommandResult r = Gonio({"watch", job}, kAlice);
  ASSERT_EQ(r.exit_code, 0) << r.Describe() << coordinator_->Stderr();
  const std::string denied = "bob may not";

  // The CLI.
  r = Gonio({"status", job}, kBob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not see job " + job + " of alice")) << r.Describe();
  std::printf("bob: gonio status: %s", r.err.c_str());
  r = Gonio({"list", "--json"}, kBob);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, Not(HasSubstr(job)));
  EXPECT_THAT(r.out, HasSubstr(bobs));
  std::printf("bob: gonio list --json: %s", r.out.c_str());
  r = Gonio({"watch", job}, kBob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not watch job " + job)) << r.Describe();
  r = Gonio({"download", job, "-o", dir_->File("stolen.db")}, kBob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not download job " + job)) << r.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir_->File("stolen.db")));
  r = Gonio({"logs", job}, kBob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not read the logs of job " + job)) << r.Describe();
  r = Gonio({"cancel", job}, kCarol);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("carol may not cancel job " + job)) << r.Describe();

  // gRPC: Detail (attempt logs), Describe and the queries.
  auto jobs = proto::JobService::NewStub(Channel());
  auto brdf = proto::BrdfService::NewStub(Channel());
  {
    grpc::ClientContext ctx;
    As(ctx, kBob);
    proto::JobDetailRequest q;
    q.set_job_id(job);
    proto::JobDetail d;
    const grpc::Status s = jobs->Detail(&ctx, q, &d);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(denied));
    EXPECT_EQ(d.tasks_size(), 0);
    std::printf("bob: Detail: %s\n", s.error_message().c_str());
  }
  {
    grpc::ClientContext ctx;
    As(ctx, kBob);
    proto::EvaluateRequest q;
    q.set_job_id(job);
    proto::Direction* in = q.add_incoming();
    in->set_theta_deg(0);
    proto::Direction* out = q.add_outgoing();
    out->set_theta_deg(10);
    proto::EvaluateResponse e;
    const grpc::Status s = brdf->Evaluate(&ctx, q, &e);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << s.error_message();
    EXPECT_EQ(e.value_size(), 0);
    std::printf("bob: Evaluate: %s\n", s.error_message().c_str());
  }
  for (const char* who : {kBob, kRoot, kCarol}) {
    grpc::ClientContext ctx;
    As(ctx, who);
    proto::AlbedoRequest q;
    q.set_job_id(job);
    proto::AlbedoResponse a;
    const grpc::Status s = brdf->Albedo(&ctx, q, &a);
    if (who == kBob) {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << s.error_message();
    } else {
      EXPECT_TRUE(s.ok()) << s.error_message();
      EXPECT_GT(a.reflectance_size(), 0);
    }
  }
  {
    grpc::ClientContext ctx;
    As(ctx, kBob);
    proto::DescribeRequest q;
    q.set_job_id(job);
    proto::DescribeResponse d;
    EXPECT_EQ(brdf->Describe(&ctx, q, &d).error_code(), grpc::StatusCode::PERMISSION_DENIED);
    EXPECT_FALSE(d.has_material());
  }

  // The dashboard follows the same rules.
  httplib::Result w = Web("/api/jobs/" + job, kBob);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->status, 403) << w->body;
  EXPECT_THAT(w->body, HasSubstr(denied));
  std::printf("bob: dashboard GET /api/jobs/%s: %d %s\n", job.c_str(), w->status, w->body.c_str());
  w = Web("/api/jobs", kBob);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->status, 200);
  EXPECT_THAT(w->body, Not(HasSubstr(job)));
  EXPECT_THAT(w->body, HasSubstr(bobs));
  w = Web("/api/jobs/" + job + "/albedo?theta=0", kBob);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->status, 403) << w->body;

  // Alice's group and the admin see it; the admin lists both jobs.
  r = Gonio({"status", job, "--json"}, kCarol);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("\"owner\":\"alice\""));
  r = Gonio({"list", "--json"}, kCarol);
  EXPECT_THAT(r.out, HasSubstr(job));
  EXPECT_THAT(r.out, Not(HasSubstr(bobs)));
  r = Gonio({"list", "--json"}, kRoot);
  EXPECT_THAT(r.out, HasSubstr(job));
  EXPECT_THAT(r.out, HasSubstr(bobs));
  std::printf("root: gonio list --json: %s", r.out.c_str());
  for (const char* who : {kAlice, kRoot}) {
    r = Gonio({"download", job, "-o", dir_->File(std::string(who).substr(0, 4) + ".db")}, who);
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    r = Gonio({"logs", job}, who);
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    w = Web("/api/jobs/" + job, who);
    ASSERT_TRUE(w);
    EXPECT_EQ(w->status, 200) << w->body;
    EXPECT_THAT(w->body, HasSubstr("attempt_log"));
  }
  r = Gonio({"status", bobs}, kRoot);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
}

// The worker list (gRPC ListWorkers and the dashboard's /api/workers) names the job each worker
// is busy on: bob sees the worker busy but not alice's job id; alice, carol (her group) and root
// see it. A worker leases alice's task and holds it, so the worker is busy throughout.
TEST_F(IsolationTest, TheWorkerListNamesOnlyJobsTheCallerMaySee) {
  const std::string job = Submit(kAlice);
  ASSERT_FALSE(job.empty());
  auto workers = proto::WorkerService::NewStub(Channel());
  std::string worker_id;
  {
    grpc::ClientContext ctx;
    As(ctx, kWorker);
    proto::RegisterRequest q;
    q.set_name("w1");
    q.set_threads(1);
    proto::RegisterResponse r;
    const grpc::Status s = workers->Register(&ctx, q, &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    worker_id = r.worker_id();
  }
  {
    grpc::ClientContext ctx;
    As(ctx, kWorker);
    proto::LeaseRequest q;
    q.set_worker_id(worker_id);
    proto::LeaseResponse r;
    const grpc::Status s = workers->Lease(&ctx, q, &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_EQ(r.task().job_id(), job);
  }
  auto jobs = proto::JobService::NewStub(Channel());
  for (const char* who : {kBob, kAlice, kCarol, kRoot}) {
    grpc::ClientContext ctx;
    As(ctx, who);
    proto::ListWorkersResponse r;
    const grpc::Status s = jobs->ListWorkers(&ctx, proto::ListWorkersRequest(), &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_EQ(r.workers_size(), 1);
    EXPECT_TRUE(r.workers(0).busy());
    EXPECT_EQ(r.workers(0).current_job_id(), who == kBob ? "" : job);
    httplib::Result web = Web("/api/workers", who);
    ASSERT_TRUE(web) << "no answer from the dashboard";
    EXPECT_EQ(web->status, 200) << web->body;
    if (who == kBob) {
      EXPECT_THAT(web->body, Not(HasSubstr(job)));
      std::printf("bob: /api/workers: %s\n", web->body.c_str());
    } else {
      EXPECT_THAT(web->body, HasSubstr(job));
    }
  }
}

}  // namespace
}  // namespace gonio
