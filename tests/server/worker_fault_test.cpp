// The worker loop against a coordinator that goes away and comes back with a fresh store: it
// backs off while the coordinator is down, registers again when it is unknown, and finishes
// the new coordinator's job.
#include <atomic>
#include <thread>

#include "gonio/server/coordinator.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/worker/worker_loop.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "test_util.h"

namespace gonio {
namespace {

absl::StatusOr<std::unique_ptr<server::CoordinatorServer>> StartOn(const std::string& dir,
                                                                   const std::string& address) {
  server::CoordinatorOptions o;
  o.data_dir = dir;
  o.listen_address = address;
  o.lease_seconds = 5;
  return server::CoordinatorServer::Start(o);
}

TEST(WorkerFaultTest, SurvivesACoordinatorRestartWithAFreshStore) {
  testing::ScratchDir first_dir, second_dir;
  auto first = StartOn(first_dir.path(), "127.0.0.1:0");
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string address = "127.0.0.1:" + std::to_string((*first)->port());

  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  auto channel = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  std::atomic<bool> stop{false};
  worker::WorkerOptions wo;
  wo.name = "survivor";
  wo.threads = 1;
  absl::Status worker_status;
  std::thread worker([&] { worker_status = worker::RunWorker(channel, wo, stop); });

  // Registered with the first coordinator, which then goes away.
  auto workers_of = [](server::CoordinatorServer& c) {
    auto jobs = proto::JobService::NewStub(c.InProcessChannel());
    grpc::ClientContext ctx;
    proto::ListWorkersResponse resp;
    EXPECT_TRUE(jobs->ListWorkers(&ctx, proto::ListWorkersRequest(), &resp).ok());
    return resp.workers_size();
  };
  for (int i = 0; i < 100 && workers_of(**first) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(workers_of(**first), 1);
  (*first)->Shutdown();
  first->reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // the worker sees UNAVAILABLE

  auto second = StartOn(second_dir.path(), address);
  ASSERT_TRUE(second.ok()) << second.status();
  auto jobs = proto::JobService::NewStub((*second)->InProcessChannel());
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    *req.mutable_plan() = testing::SmallPlan();
    req.mutable_plan()->set_rays(100);
    ASSERT_TRUE(jobs->Submit(&ctx, req, &submitted).ok());
  }
  proto::JobStatus st;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    grpc::ClientContext ctx;
    proto::GetJobRequest req;
    req.set_job_id(submitted.job_id());
    ASSERT_TRUE(jobs->Get(&ctx, req, &st).ok());
  } while (st.state() != proto::SUCCEEDED && std::chrono::steady_clock::now() < give_up);
  EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  EXPECT_EQ(workers_of(**second), 1);  // registered again under a new id

  stop = true;
  worker.join();
  EXPECT_TRUE(worker_status.ok()) << worker_status;
}

TEST(WorkerFaultTest, AbandonsATaskWhoseJobIsCancelled) {
  testing::ScratchDir dir;
  server::CoordinatorOptions o;
  o.data_dir = dir.path();
  o.lease_seconds = 0.6;  // heartbeats every 0.2 s
  auto coordinator = server::CoordinatorServer::Start(o);
  ASSERT_TRUE(coordinator.ok()) << coordinator.status();
  auto channel = (*coordinator)->InProcessChannel();
  auto jobs = proto::JobService::NewStub(channel);
  // The big job's film has a slightly rough top, so its rays are traced one by one: a flat
  // film's single ray tree stands for all 10^6 rays and finishes in 10 ms (worker/tracer.cpp).
  auto submit = [&](uint64_t rays) {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    if (rays > 1000) {
      req.mutable_material()->set_tile_width_um(200);
      proto::GaussianRough* g =
          req.mutable_material()->mutable_layers(0)->mutable_top()->mutable_gaussian();
      g->set_rms_height_um(0.01);
      g->set_correlation_length_um(20);
      g->set_seed(3);
    }
    req.mutable_plan()->add_theta_deg(0);
    req.mutable_plan()->set_wavelengths(4);
    req.mutable_plan()->set_rays(rays);
    proto::SubmitResponse resp;
    EXPECT_TRUE(jobs->Submit(&ctx, req, &resp).ok());
    return resp.job_id();
  };
  auto state = [&](const std::string& id) {
    grpc::ClientContext ctx;
    proto::GetJobRequest req;
    req.set_job_id(id);
    proto::JobStatus st;
    EXPECT_TRUE(jobs->Get(&ctx, req, &st).ok());
    return st;
  };
  const std::string big = submit(1'000'000);  // tens of seconds on one thread
  std::atomic<bool> stop{false};
  worker::WorkerOptions wo;
  wo.threads = 1;
  std::thread worker([&] { worker::RunWorker(channel, wo, stop).IgnoreError(); });
  for (int i = 0; i < 100 && state(big).tasks_running() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(state(big).tasks_running(), 1u);
  {
    grpc::ClientContext ctx;
    proto::CancelJobRequest req;
    req.set_job_id(big);
    proto::JobStatus st;
    ASSERT_TRUE(jobs->Cancel(&ctx, req, &st).ok());
  }
  const std::string small = submit(100);
  const auto start = std::chrono::steady_clock::now();
  while (state(small).state() != proto::SUCCEEDED &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(state(small).state(), proto::SUCCEEDED);
  // The heartbeat that finds the job cancelled stops the trace within about one interval.
  EXPECT_LT(waited, 2.5);
  stop = true;
  worker.join();
}

}  // namespace
}  // namespace gonio
