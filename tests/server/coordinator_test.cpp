// The coordinator's gRPC services over an in-process channel, with the test playing the worker,
// then with the real worker loop.
#include "gonio/server/coordinator.h"

#include <atomic>
#include <fstream>
#include <thread>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/sphere.h"
#include "gonio/worker/worker_loop.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "test_util.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

class CoordinatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CoordinatorOptions o;
    o.data_dir = dir_.path();
    o.lease_seconds = 10;
    absl::StatusOr<std::unique_ptr<CoordinatorServer>> s = CoordinatorServer::Start(o);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    EXPECT_EQ(server_->port(), 0);
    channel_ = server_->InProcessChannel();
    jobs_ = proto::JobService::NewStub(channel_);
    workers_ = proto::WorkerService::NewStub(channel_);
    brdf_ = proto::BrdfService::NewStub(channel_);
  }

  grpc::Status Submit(const proto::SamplingPlan& plan, std::string* id) {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    *req.mutable_plan() = plan;
    proto::SubmitResponse resp;
    grpc::Status s = jobs_->Submit(&ctx, req, &resp);
    *id = resp.job_id();
    return s;
  }
  proto::JobStatus Get(const std::string& id) {
    grpc::ClientContext ctx;
    proto::GetJobRequest req;
    req.set_job_id(id);
    proto::JobStatus resp;
    EXPECT_TRUE(jobs_->Get(&ctx, req, &resp).ok());
    return resp;
  }

  testing::ScratchDir dir_;
  std::unique_ptr<CoordinatorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<proto::JobService::Stub> jobs_;
  std::unique_ptr<proto::WorkerService::Stub> workers_;
  std::unique_ptr<proto::BrdfService::Stub> brdf_;
};

TEST_F(CoordinatorTest, HealthIsServing) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  for (const char* service :
       {"", "gonio.proto.JobService", "gonio.proto.WorkerService", "gonio.proto.BrdfService"}) {
    grpc::ClientContext ctx;
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(&ctx, req, &resp).ok()) << service;
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING) << service;
  }
}

// Server reflection lists the three services. Debian ships no reflection .proto, so the request
// is written by hand: ServerReflectionRequest{list_services: ""} is field 7, empty.
TEST_F(CoordinatorTest, ReflectionListsTheServices) {
  grpc::GenericStub stub(channel_);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto call =
      stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  auto step = [&](intptr_t tag) {
    void* got = nullptr;
    bool ok = false;
    EXPECT_TRUE(cq.Next(&got, &ok));
    EXPECT_EQ(got, reinterpret_cast<void*>(tag));
    return ok;
  };
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(step(1));
  grpc::Slice slice(std::string("\x3a\x00", 2));
  grpc::ByteBuffer request(&slice, 1);
  call->Write(request, reinterpret_cast<void*>(2));
  ASSERT_TRUE(step(2));
  call->WritesDone(reinterpret_cast<void*>(3));
  ASSERT_TRUE(step(3));
  grpc::ByteBuffer response;
  call->Read(&response, reinterpret_cast<void*>(4));
  ASSERT_TRUE(step(4));
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string bytes;
  for (const grpc::Slice& s : slices)
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  step(5);
  EXPECT_TRUE(status.ok()) << status.error_message();
  cq.Shutdown();
  void* got;
  bool ok;
  while (cq.Next(&got, &ok)) {
  }
  for (const char* service : {"gonio.proto.JobService", "gonio.proto.WorkerService",
                              "gonio.proto.BrdfService", "grpc.health.v1.Health"}) {
    EXPECT_THAT(bytes, HasSubstr(service));
  }
}

TEST_F(CoordinatorTest, BadInputIsInvalidArgumentAndTheServerKeepsServing) {
  proto::SamplingPlan plan = testing::SmallPlan();
  plan.set_rays(0);
  std::string id;
  grpc::Status s = Submit(plan, &id);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), StartsWith("plan.rays: "));

  grpc::ClientContext ctx;
  proto::GetJobRequest req;
  req.set_job_id("j-doesnotexist");
  proto::JobStatus st;
  EXPECT_EQ(jobs_->Get(&ctx, req, &st).error_code(), grpc::StatusCode::NOT_FOUND);

  EXPECT_TRUE(Submit(testing::SmallPlan(), &id).ok());
  EXPECT_EQ(Get(id).state(), proto::QUEUED);
}

TEST_F(CoordinatorTest, FakeWorkerJobSucceedsAndDownloadsWithMatchingChecksum) {
  const proto::SamplingPlan plan = testing::SmallPlan();
  std::string id;
  ASSERT_TRUE(Submit(plan, &id).ok());

  // Watch from the start; it must end by itself with the final state.
  std::vector<proto::JobStatus> seen;
  std::thread watcher([&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    proto::WatchJobRequest req;
    req.set_job_id(id);
    auto reader = jobs_->Watch(&ctx, req);
    proto::JobStatus st;
    while (reader->Read(&st)) seen.push_back(st);
    EXPECT_TRUE(reader->Finish().ok());
  });

  proto::RegisterResponse reg;
  {
    grpc::ClientContext ctx;
    proto::RegisterRequest req;
    req.set_name("fake");
    req.set_threads(1);
    ASSERT_TRUE(workers_->Register(&ctx, req, &reg).ok());
    EXPECT_EQ(reg.lease_seconds(), 10);
    EXPECT_GT(reg.heartbeat_seconds(), 0);
    EXPECT_LT(reg.heartbeat_seconds(), reg.lease_seconds());
  }
  for (uint32_t i = 0; i < 3; ++i) {
    proto::LeaseResponse lease;
    {
      grpc::ClientContext ctx;
      proto::LeaseRequest req;
      req.set_worker_id(reg.worker_id());
      ASSERT_TRUE(workers_->Lease(&ctx, req, &lease).ok());
      ASSERT_TRUE(lease.has_task());
      EXPECT_EQ(lease.task().task_index(), i);
    }
    {
      grpc::ClientContext ctx;
      proto::HeartbeatRequest req;
      req.set_worker_id(reg.worker_id());
      req.set_lease_id(lease.task().lease_id());
      proto::HeartbeatResponse resp;
      ASSERT_TRUE(workers_->Heartbeat(&ctx, req, &resp).ok());
      EXPECT_TRUE(resp.keep_going());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));  // let the watcher see it
    grpc::ClientContext ctx;
    proto::CompleteRequest req;
    req.set_worker_id(reg.worker_id());
    req.set_lease_id(lease.task().lease_id());
    *req.mutable_tree() = testing::FakeTree(plan, i);
    proto::CompleteResponse resp;
    ASSERT_TRUE(workers_->Complete(&ctx, req, &resp).ok());
    EXPECT_TRUE(resp.accepted());
  }
  {
    grpc::ClientContext ctx;
    proto::LeaseRequest req;
    req.set_worker_id(reg.worker_id());
    proto::LeaseResponse lease;
    ASSERT_TRUE(workers_->Lease(&ctx, req, &lease).ok());
    EXPECT_FALSE(lease.has_task());
    EXPECT_GT(lease.retry_after_seconds(), 0);
  }
  watcher.join();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().state(), proto::SUCCEEDED) << seen.back().error();
  EXPECT_EQ(seen.back().tasks_done(), 3u);
  EXPECT_GE(seen.size(), 4u);  // RUNNING with 0, 1, 2 done, then SUCCEEDED

  proto::DescribeResponse desc;
  {
    grpc::ClientContext ctx;
    proto::DescribeRequest req;
    req.set_job_id(id);
    ASSERT_TRUE(brdf_->Describe(&ctx, req, &desc).ok());
  }
  EXPECT_EQ(desc.sha256().size(), 64u);
  EXPECT_EQ(desc.wavelength_nm_size(), 4);
  EXPECT_DOUBLE_EQ(desc.wavelength_nm(0), 430.0);  // 4 bins over 380-780 nm
  EXPECT_EQ(desc.incident_size(), 3);
  EXPECT_EQ(desc.records(), 3u);
  EXPECT_EQ(desc.material().name(), "test-film");

  std::string bytes;
  int chunks = 0;
  {
    grpc::ClientContext ctx;
    proto::DownloadRequest req;
    req.set_job_id(id);
    req.set_chunk_bytes(4096);
    auto reader = brdf_->Download(&ctx, req);
    proto::DownloadChunk chunk;
    while (reader->Read(&chunk)) {
      EXPECT_EQ(chunk.offset(), bytes.size());
      EXPECT_EQ(chunk.total_bytes(), desc.database_bytes());
      EXPECT_EQ(chunk.sha256(), desc.sha256());
      EXPECT_LE(chunk.data().size(), 4096u);
      bytes += chunk.data();
      ++chunks;
    }
    ASSERT_TRUE(reader->Finish().ok());
  }
  EXPECT_EQ(bytes.size(), desc.database_bytes());
  EXPECT_GT(chunks, 1);
  const std::string copy = dir_.path() + "/downloaded.db";
  std::ofstream(copy, std::ios::binary) << bytes;
  EXPECT_EQ(*storage::FileSha256(copy), desc.sha256());
  ASSERT_TRUE(storage::ReadBrdfDatabase(copy).ok());

  // Eq. 9 on the hand-made record: ratio over the cell's projected solid angle.
  proto::EvaluateRequest ereq;
  ereq.set_job_id(id);
  ereq.add_incoming()->set_theta_deg(30);
  proto::Direction* out = ereq.add_outgoing();
  out->set_theta_deg(30);
  out->set_phi_deg(180);
  proto::EvaluateResponse eresp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(brdf_->Evaluate(&ctx, ereq, &eresp).ok());
  }
  ASSERT_EQ(eresp.value_size(), 1);
  ASSERT_EQ(eresp.value(0).value_size(), 4);
  // The service evaluates as the storage library does on the downloaded database (the point
  // value of eq. 9, smooth over the cell and conserving its flux, issue 7).
  absl::StatusOr<storage::BrdfDatabase> local = storage::ReadBrdfDatabase(copy);
  ASSERT_TRUE(local.ok());
  const double expected =
      (*storage::EvaluateBrdf(local->sphere, ereq.incoming(0), ereq.outgoing(0)))[0];
  EXPECT_GT(expected, 0);
  EXPECT_NEAR(eresp.value(0).value(0), expected, 1e-12 * expected);
  ereq.add_incoming()->set_theta_deg(0);  // unpaired
  {
    grpc::ClientContext ctx;
    grpc::Status s = brdf_->Evaluate(&ctx, ereq, &eresp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), StartsWith("outgoing: "));
  }

  grpc::ClientContext ctx;
  proto::ListWorkersResponse listed;
  ASSERT_TRUE(jobs_->ListWorkers(&ctx, proto::ListWorkersRequest(), &listed).ok());
  ASSERT_EQ(listed.workers_size(), 1);
  EXPECT_EQ(listed.workers(0).name(), "fake");
  EXPECT_EQ(listed.workers(0).tasks_completed(), 3u);
}

TEST_F(CoordinatorTest, DownloadOfAnUnfinishedJobIsFailedPrecondition) {
  std::string id;
  ASSERT_TRUE(Submit(testing::SmallPlan(), &id).ok());
  grpc::ClientContext ctx;
  proto::DownloadRequest req;
  req.set_job_id(id);
  auto reader = brdf_->Download(&ctx, req);
  proto::DownloadChunk chunk;
  EXPECT_FALSE(reader->Read(&chunk));
  grpc::Status s = reader->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(s.error_message(), HasSubstr("QUEUED"));
}

TEST_F(CoordinatorTest, CancelEndsTheWatch) {
  std::string id;
  ASSERT_TRUE(Submit(testing::SmallPlan(), &id).ok());
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    grpc::ClientContext ctx;
    proto::CancelJobRequest req;
    req.set_job_id(id);
    proto::JobStatus st;
    EXPECT_TRUE(jobs_->Cancel(&ctx, req, &st).ok());
  });
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  proto::WatchJobRequest req;
  req.set_job_id(id);
  auto reader = jobs_->Watch(&ctx, req);
  proto::JobStatus st, last;
  while (reader->Read(&st)) last = st;
  EXPECT_TRUE(reader->Finish().ok());
  canceller.join();
  EXPECT_EQ(last.state(), proto::CANCELLED);
}

// The real worker loop and tracer, in process: a small job end to end.
TEST_F(CoordinatorTest, WorkerLoopRunsAJobToTheEnd) {
  proto::SamplingPlan plan = testing::SmallPlan();
  plan.set_rays(200);
  std::string id;
  ASSERT_TRUE(Submit(plan, &id).ok());
  std::atomic<bool> stop{false};
  worker::WorkerOptions wo;
  wo.name = "loop";
  wo.threads = 1;
  absl::Status worker_status;
  std::thread worker([&] { worker_status = worker::RunWorker(channel_, wo, stop); });
  proto::JobStatus st;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    st = Get(id);
  } while (st.state() != proto::SUCCEEDED && st.state() != proto::FAILED &&
           std::chrono::steady_clock::now() < give_up);
  stop = true;
  worker.join();
  EXPECT_TRUE(worker_status.ok()) << worker_status;
  EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  EXPECT_GT(st.database_bytes(), 0u);
}

TEST(CoordinatorLeaseTest, TheSweeperRequeuesAnExpiredLease) {
  testing::ScratchDir dir;
  CoordinatorOptions o;
  o.data_dir = dir.path();
  o.lease_seconds = 0.2;
  absl::StatusOr<std::unique_ptr<CoordinatorServer>> s = CoordinatorServer::Start(o);
  ASSERT_TRUE(s.ok()) << s.status();
  auto channel = (*s)->InProcessChannel();
  auto jobs = proto::JobService::NewStub(channel);
  auto workers = proto::WorkerService::NewStub(channel);
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    *req.mutable_plan() = testing::SmallPlan();
    ASSERT_TRUE(jobs->Submit(&ctx, req, &submitted).ok());
  }
  proto::RegisterResponse reg;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(workers->Register(&ctx, proto::RegisterRequest(), &reg).ok());
  }
  proto::LeaseResponse lease;
  {
    grpc::ClientContext ctx;
    proto::LeaseRequest req;
    req.set_worker_id(reg.worker_id());
    ASSERT_TRUE(workers->Lease(&ctx, req, &lease).ok());
    ASSERT_TRUE(lease.has_task());
  }
  auto running = [&] {
    grpc::ClientContext ctx;
    proto::GetJobRequest req;
    req.set_job_id(submitted.job_id());
    proto::JobStatus st;
    EXPECT_TRUE(jobs->Get(&ctx, req, &st).ok());
    return st.tasks_running();
  };
  EXPECT_EQ(running(), 1u);
  // No worker call in between: only the background sweeper can re-queue it.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(running(), 0u);
  grpc::ClientContext ctx;
  proto::HeartbeatRequest req;
  req.set_worker_id(reg.worker_id());
  req.set_lease_id(lease.task().lease_id());
  proto::HeartbeatResponse resp;
  ASSERT_TRUE(workers->Heartbeat(&ctx, req, &resp).ok());
  EXPECT_FALSE(resp.keep_going());
}

TEST(CoordinatorListenTest, BindsAnEphemeralPort) {
  testing::ScratchDir dir;
  CoordinatorOptions o;
  o.data_dir = dir.path();
  o.listen_address = "127.0.0.1:0";
  absl::StatusOr<std::unique_ptr<CoordinatorServer>> s = CoordinatorServer::Start(o);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_GT((*s)->port(), 0);
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string((*s)->port()),
                                     grpc::InsecureChannelCredentials());
  auto jobs = proto::JobService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  proto::ListJobsResponse resp;
  EXPECT_TRUE(jobs->List(&ctx, proto::ListJobsRequest(), &resp).ok());
  // A second coordinator on the same port is refused with a status, not a crash.
  o.listen_address = "127.0.0.1:" + std::to_string((*s)->port());
  testing::ScratchDir dir2;
  o.data_dir = dir2.path();
  absl::StatusOr<std::unique_ptr<CoordinatorServer>> clash = CoordinatorServer::Start(o);
  EXPECT_EQ(clash.status().code(), absl::StatusCode::kUnavailable);
  (*s)->Shutdown();
  (*s)->Wait();
}

}  // namespace
}  // namespace gonio::server
