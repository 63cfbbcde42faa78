// Issue 13's coordinator bugs, in process: each test fails on the code before the fix.
//   B1  the direction count wrapped in int          B2  forged or broken results were published
//   B5  a downtime longer than a lease lost work    B6  a changed job database was served
//   B7  a damaged, empty or missing jobs.sqlite     B9  a 1e-300 um layer passed submit
// and the limits each coordinator flag sets. The process-level ones (B1's memory bound, B3 disk
// full, B4 SIGTERM, B8 watch) are in harden_process_test.cpp.
#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "gmock/gmock.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/server/coordinator.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/sphere.h"
#include "gonio/worker/tracer.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "job_store.h"
#include "sql_util.h"
#include "test_util.h"

namespace gonio::server {
namespace {

namespace fs = std::filesystem;
using gonio::testing::SqlInt;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

class HardenTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobStore> Open(int max_attempts = 3,
                                 const std::function<void(JobStoreOptions&)>& tweak = {}) {
    absl::StatusOr<std::unique_ptr<JobStore>> store = TryOpen(max_attempts, tweak);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }
  absl::StatusOr<std::unique_ptr<JobStore>> TryOpen(
      int max_attempts = 3, const std::function<void(JobStoreOptions&)>& tweak = {}) {
    JobStoreOptions o;
    o.data_dir = dir_.path();
    o.lease_seconds = 10;
    o.max_task_attempts = max_attempts;
    o.now_ms = [this] { return now_ms_.load(); };
    if (tweak) tweak(o);
    return JobStore::Open(o);
  }
  // Runs a whole job of SmallPlan with FakeTrees; returns its id.
  std::string FinishedJob(JobStore& store) {
    const std::string job = *store.SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
    const std::string w = *store.RegisterWorker("honest", 1);
    for (uint32_t i = 0; i < 3; ++i) {
      const proto::Task t = **store.LeaseTask(w);
      EXPECT_TRUE(*store.CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), i)));
    }
    EXPECT_EQ(store.GetJob(job)->state(), proto::SUCCEEDED);
    return job;
  }
  void Advance(double seconds) { now_ms_ += static_cast<int64_t>(seconds * 1000); }

  testing::ScratchDir dir_;
  std::atomic<int64_t> now_ms_{1'700'000'000'000};
};

void Sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

// B1: 32768 theta x 65536 phi is 2^31 directions, which wrapped an int negative and passed.
TEST(HardenPlanTest, B1TheDirectionCountIsCheckedIn64Bits) {
  proto::SamplingPlan p;
  for (int i = 0; i < 32768; ++i) p.add_theta_deg(89.0 * i / 32768);
  for (int j = 0; j < 65536; ++j) p.add_phi_deg(-360.0 + 720.0 * j / 65536);
  const absl::Status s = proto::ValidatePlan(proto::WithDefaults(p));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              StartsWith("plan.theta_deg: at most 100000 incident directions"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("= 2147483648"));
}

// B2: any client may register as a worker. A forged or broken result fails its attempt, names
// the worker, and never reaches the merge or a download.
TEST_F(HardenTest, B2ForgedAndBrokenResultsFailTheAttemptNotTheJob) {
  auto store = Open(/*max_attempts=*/1);
  const proto::SamplingPlan plan = testing::SmallPlan();
  struct Forgery {
    const char* what;
    std::function<void(proto::CaptureTree&)> edit;
    const char* expect;
  };
  const std::vector<Forgery> forgeries = {
      {"huge ratio", [](proto::CaptureTree& t) { t.mutable_records(0)->set_ratio(0, 1e300); },
       "records[0].ratio[0]: 1e+300 is outside [0, 1.5]"},
      {"NaN ratio", [](proto::CaptureTree& t) { t.mutable_records(0)->set_ratio(1, std::nan("")); },
       "records[0].ratio[1]: nan is outside"},
      {"no rays", [](proto::CaptureTree& t) { t.mutable_records(0)->set_ray_count(0); },
       "records[0].ray_count: a record needs at least one ray"},
      {"energy 5", [](proto::CaptureTree& t) { t.mutable_energy()->set_reflected(0, 5.0); },
       "energy.reflected[0]: 5 is not a fraction of the incident power"},
      {"unbalanced ledger", [](proto::CaptureTree& t) { t.mutable_energy()->set_absorbed(2, 0.5); },
       "energy[2]: the ledger sums to"},
      {"ratios beyond the ledger",
       [](proto::CaptureTree& t) { t.mutable_records(0)->set_ratio(3, 0.9); },
       "records.ratio[3]: reflected ratios sum to 0.9"},
      {"wrong incident", [](proto::CaptureTree& t) { t.mutable_incident()->set_theta_deg(45); },
       "incident: (45, 0) is not task 0's direction (0, 0)"},
      {"wrong bins", [](proto::CaptureTree& t) { t.set_wavelength_nm(2, 600.5); },
       "wavelength_nm[2]: 600.5 is not the plan's bin centre"},
      {"wrong rays", [](proto::CaptureTree& t) { t.set_rays(1); }, "rays: 1, the plan traces 100"},
      {"stray key bits",
       [](proto::CaptureTree& t) { t.mutable_records(0)->set_key(t.records(0).key() | (1 << 20)); },
       "records[0].key: "},
      {"cell twice",
       [](proto::CaptureTree& t) {
         *t.add_records() = t.records(0);
         for (int b = 0; b < 4; ++b) t.mutable_records(1)->set_ratio(b, 0);
       },
       "appears twice"},
  };
  const std::string mallory = *store->RegisterWorker("mallory", 1);
  for (const Forgery& f : forgeries) {
    const std::string job = *store->SubmitJob(testing::FilmMaterial(), plan);
    const proto::Task t = **store->LeaseTask(mallory);
    proto::CaptureTree tree = testing::FakeTree(plan, t.task_index());
    f.edit(tree);
    EXPECT_FALSE(*store->CompleteTask(mallory, t.lease_id(), tree)) << f.what;
    const proto::JobStatus st = *store->GetJob(job);
    EXPECT_EQ(st.state(), proto::FAILED) << f.what;  // max_attempts 1: the attempt ended it
    EXPECT_THAT(st.error(), HasSubstr("invalid result: ")) << f.what;
    EXPECT_THAT(st.error(), HasSubstr(f.expect)) << f.what;
    EXPECT_THAT(st.error(), HasSubstr("(worker 'mallory')")) << f.what;
    EXPECT_THAT(st.error(), Not(HasSubstr("merge"))) << f.what;
  }
  // Honest results still go through.
  FinishedJob(*store);
}

// B2, the attempt is re-queued: an honest worker then finishes the job.
TEST_F(HardenTest, B2AForgedResultIsRetriedByAnotherWorker) {
  auto store = Open(/*max_attempts=*/3);
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), plan);
  const std::string mallory = *store->RegisterWorker("mallory", 1);
  const std::string honest = *store->RegisterWorker("honest", 1);
  const proto::Task t = **store->LeaseTask(mallory);
  proto::CaptureTree forged = testing::FakeTree(plan, t.task_index());
  forged.mutable_records(0)->set_ratio(0, 1e300);
  forged.mutable_energy()->set_reflected(0, 5.0);
  EXPECT_FALSE(*store->CompleteTask(mallory, t.lease_id(), forged));
  for (uint32_t i = 0; i < 3; ++i) {
    const proto::Task h = **store->LeaseTask(honest);
    EXPECT_TRUE(
        *store->CompleteTask(honest, h.lease_id(), testing::FakeTree(plan, h.task_index())));
  }
  EXPECT_EQ(store->GetJob(job)->state(), proto::SUCCEEDED);
  absl::StatusOr<JobArtifact> a = store->GetArtifact(job);
  ASSERT_TRUE(a.ok());
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(a->path);
  ASSERT_TRUE(db.ok());
  EXPECT_DOUBLE_EQ(db->sphere.incident(0).records(0).ratio(0), 0.1);
}

// B5: a coordinator down for longer than a lease gives every live lease its downtime back, so
// the result a worker finished meanwhile counts, without another attempt.
TEST_F(HardenTest, B5ARestartExtendsLiveLeasesByTheDowntime) {
  std::string job, w, lease;
  {
    auto store = Open();
    job = *store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
    w = *store->RegisterWorker("w", 1);
    lease = (**store->LeaseTask(w)).lease_id();
    Advance(2);
    ASSERT_TRUE(store->SweepExpiredLeases().ok());  // the store records itself alive
    Advance(1);
  }             // killed at +3 s; the lease (10 s) would run out at +10 s
  Advance(60);  // down for a minute
  auto store = Open();
  ASSERT_NE(store, nullptr);
  Advance(5);  // 5 s after the restart, 68 s after the lease was taken
  EXPECT_TRUE(*store->Heartbeat(w, lease));
  EXPECT_TRUE(*store->CompleteTask(w, lease, testing::FakeTree(testing::SmallPlan(), 0)));
  EXPECT_EQ(SqlInt(dir_.path() + "/jobs.sqlite",
                   "SELECT attempts FROM tasks WHERE idx = 0 AND job_id = '" + job + "'"),
            1);
  // A lease still expires when nobody heartbeats it after the restart.
  const std::string lease1 = (**store->LeaseTask(w)).lease_id();
  Advance(11);
  ASSERT_TRUE(store->SweepExpiredLeases().ok());
  EXPECT_FALSE(*store->Heartbeat(w, lease1));
}

// B6: a finished job's database whose bytes changed is DATA_LOSS for Evaluate and Download,
// not served.
TEST(HardenServiceTest, B6AChangedJobDatabaseIsDataLoss) {
  testing::ScratchDir dir;
  CoordinatorOptions o;
  o.data_dir = dir.path();
  auto server = CoordinatorServer::Start(o);
  ASSERT_TRUE(server.ok()) << server.status();
  auto channel = (*server)->InProcessChannel();
  auto jobs = proto::JobService::NewStub(channel);
  auto workers = proto::WorkerService::NewStub(channel);
  auto brdf = proto::BrdfService::NewStub(channel);
  const proto::SamplingPlan plan = testing::SmallPlan();
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    *req.mutable_plan() = plan;
    ASSERT_TRUE(jobs->Submit(&ctx, req, &submitted).ok());
  }
  proto::RegisterResponse reg;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(workers->Register(&ctx, proto::RegisterRequest(), &reg).ok());
  }
  for (int i = 0; i < 3; ++i) {
    proto::LeaseResponse lease;
    grpc::ClientContext lctx;
    proto::LeaseRequest lreq;
    lreq.set_worker_id(reg.worker_id());
    ASSERT_TRUE(workers->Lease(&lctx, lreq, &lease).ok());
    grpc::ClientContext ctx;
    proto::CompleteRequest req;
    req.set_worker_id(reg.worker_id());
    req.set_lease_id(lease.task().lease_id());
    *req.mutable_tree() = testing::FakeTree(plan, lease.task().task_index());
    proto::CompleteResponse resp;
    ASSERT_TRUE(workers->Complete(&ctx, req, &resp).ok());
  }
  auto evaluate = [&] {
    grpc::ClientContext ctx;
    proto::EvaluateRequest req;
    req.set_job_id(submitted.job_id());
    req.add_incoming()->set_theta_deg(0);
    proto::Direction* out = req.add_outgoing();
    out->set_theta_deg(10);
    out->set_phi_deg(180);
    proto::EvaluateResponse resp;
    return brdf->Evaluate(&ctx, req, &resp);
  };
  auto download = [&] {
    grpc::ClientContext ctx;
    proto::DownloadRequest req;
    req.set_job_id(submitted.job_id());
    auto reader = brdf->Download(&ctx, req);
    proto::DownloadChunk chunk;
    while (reader->Read(&chunk)) {
    }
    return reader->Finish();
  };
  // Tampered with while the coordinator is down: a ratio changed in place (same size), and the
  // file still reads as a BRDF database.
  (*server)->Shutdown();
  server->reset();
  const std::string path = dir.path() + "/jobs/" + submitted.job_id() + ".db";
  ASSERT_TRUE(fs::exists(path));
  const auto size = fs::file_size(path);
  Sql(path, "UPDATE records SET ratio = replace(ratio, '0.1', '0.9') WHERE incident_idx = 0;");
  ASSERT_EQ(fs::file_size(path), size);
  absl::StatusOr<storage::BrdfDatabase> tampered = storage::ReadBrdfDatabase(path);
  ASSERT_TRUE(tampered.ok()) << tampered.status();
  ASSERT_DOUBLE_EQ(tampered->sphere.incident(0).records(0).ratio(0), 0.9);

  server = CoordinatorServer::Start(o);
  ASSERT_TRUE(server.ok()) << server.status();
  channel = (*server)->InProcessChannel();
  brdf = proto::BrdfService::NewStub(channel);
  const grpc::Status e = evaluate();
  EXPECT_EQ(e.error_code(), grpc::StatusCode::DATA_LOSS) << e.error_message();
  EXPECT_THAT(e.error_message(), HasSubstr("changed on disk"));
  const grpc::Status d = download();
  EXPECT_EQ(d.error_code(), grpc::StatusCode::DATA_LOSS) << d.error_message();
  EXPECT_THAT(d.error_message(), HasSubstr("changed on disk"));
}

// B7: a damaged page of jobs.sqlite stops the coordinator at start, naming the file and what
// to do, instead of surfacing at some later call.
TEST_F(HardenTest, B7ADamagedStoreIsRefusedAtStart) {
  {
    auto store = Open();
    for (int i = 0; i < 40; ++i) {
      ASSERT_TRUE(store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan()).ok());
    }
  }
  const std::string path = dir_.path() + "/jobs.sqlite";
  const int64_t page = SqlInt(path, "PRAGMA page_size");
  const int64_t root =
      SqlInt(path, "SELECT rootpage FROM sqlite_master WHERE name = 'tasks_by_state'");
  ASSERT_GT(root, 1);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp((root - 1) * page + 8);  // past the b-tree page header's first bytes
    const std::string junk(std::size_t(page / 2), '\x5a');
    f.write(junk.data(), std::streamsize(junk.size()));
  }
  absl::StatusOr<std::unique_ptr<JobStore>> store = TryOpen();
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(store.status().message()),
              HasSubstr(path + " is damaged (PRAGMA quick_check: "));
  EXPECT_THAT(std::string(store.status().message()), HasSubstr("restore it from a backup"));
}

// B7: jobs.sqlite truncated to nothing (or gone) beside job databases would start as an empty
// store and orphan every job.
TEST_F(HardenTest, B7AnEmptyOrMissingStoreBesideJobDatabasesIsRefused) {
  {
    auto store = Open();
    FinishedJob(*store);
  }
  const std::string path = dir_.path() + "/jobs.sqlite";
  fs::resize_file(path, 0);
  absl::StatusOr<std::unique_ptr<JobStore>> store = TryOpen();
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(store.status().message()),
              HasSubstr(path + " is empty (0 bytes) but " + dir_.path() + "/jobs holds 1 job"));
  EXPECT_EQ(fs::file_size(path), 0u);  // left as found

  fs::remove(path);
  store = TryOpen();
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(std::string(store.status().message()), HasSubstr(path + " is missing but"));

  // An operator who means to start afresh moves the databases aside.
  fs::rename(dir_.path() + "/jobs", dir_.path() + "/jobs.old");
  EXPECT_NE(Open(), nullptr);
}

// Issue 27: a merge that failed (here its file cannot be written) can be retried once the cause
// is gone: the kept results are merged again, without tracing anything again.
TEST_F(HardenTest, AFailedMergeIsRetriedFromItsKeptResults) {
  auto store = Open();
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
  const std::string blocker = dir_.path() + "/jobs/" + job + ".db/occupied";
  fs::create_directories(blocker);  // the merge's write fails
  const std::string w = *store->RegisterWorker("w", 1);
  for (uint32_t i = 0; i < 3; ++i) {
    const proto::Task t = **store->LeaseTask(w);
    EXPECT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), i)));
  }
  EXPECT_EQ(store->GetJob(job)->state(), proto::FAILED);
  EXPECT_THAT(store->GetJob(job)->error(), StartsWith("merge: "));
  // Still blocked: it fails again, with the reason.
  absl::StatusOr<proto::JobStatus> st = store->RetryJob(job);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->state(), proto::FAILED);
  EXPECT_THAT(st->error(), StartsWith("merge: "));
  fs::remove_all(dir_.path() + "/jobs/" + job + ".db");
  st = store->RetryJob(job);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->state(), proto::SUCCEEDED) << st->error();
  EXPECT_TRUE(store->GetArtifact(job).ok());
  EXPECT_EQ(store->LeaseTask(w)->has_value(), false) << "nothing was traced again";
  // A succeeded job is not retried.
  EXPECT_EQ(store->RetryJob(job).status().code(), absl::StatusCode::kFailedPrecondition);
  std::printf("failed merge retried: %s\n", proto::JobState_Name(st->state()).c_str());
}

// B9: a physically impossible layer is refused at submit, naming the field, and the bound is
// the tracer's own: just above it traces, just below it the tracer refuses too.
TEST_F(HardenTest, B9AnImpossiblyThinLayerIsRefusedAtSubmit) {
  auto store = Open();
  proto::Material m = testing::FilmMaterial();
  m.mutable_layers(0)->set_thickness_um(1e-300);
  absl::StatusOr<std::string> id = store->SubmitJob(m, testing::SmallPlan());
  EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(id.status().message()),
              StartsWith("material.layers[0].thickness_um: the layer is 1e-300 um thick; layers "
                         "must be thicker than 0.01 um"));

  proto::SamplingPlan plan = proto::WithDefaults(testing::SmallPlan());
  worker::TraceOptions trace;
  trace.threads = 1;
  for (double t : {0.0099, 0.0101}) {
    m.mutable_layers(0)->set_thickness_um(t);
    const bool valid = proto::ValidateMaterial(m).ok();
    absl::StatusOr<proto::CaptureTree> tree =
        worker::TraceTask(m, plan, 0, proto::IncidentDirections(plan)[0], trace);
    EXPECT_EQ(valid, t > 0.01) << t;
    EXPECT_EQ(tree.ok(), valid) << t << ": " << tree.status();
    if (tree.ok()) {
      EXPECT_TRUE(storage::CheckCaptureTree(plan, 0, *tree).ok());
    }
  }
}

// Limits, each a coordinator flag (gonio-coordinator --help lists them).
TEST_F(HardenTest, LimitsRefuseWhatOneRequestMayNotCost) {
  auto store = Open(3, [](JobStoreOptions& o) {
    o.max_material_bytes = 4096;
    o.plan_limits.max_directions = 2;
    o.plan_limits.max_rays = 1000;
    o.material_limits.max_layers = 2;
    o.material_limits.max_inclusions_per_tile = 10;
    o.max_workers = 2;
  });
  proto::Material big = testing::FilmMaterial();
  big.set_description(std::string(50 << 10, 'x'));
  EXPECT_THAT(std::string(store->SubmitJob(big, testing::SmallPlan()).status().message()),
              StartsWith("material: 51"));
  EXPECT_THAT(std::string(store->SubmitJob(big, testing::SmallPlan()).status().message()),
              HasSubstr("bytes, at most 4096 (the coordinator's --max-material-bytes)"));
  EXPECT_THAT(
      std::string(
          store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan()).status().message()),
      StartsWith("plan.theta_deg: at most 2 incident directions (theta x phi), got 3"));
  proto::SamplingPlan two = testing::SmallPlan();
  two.clear_theta_deg();
  two.add_theta_deg(0);
  two.add_theta_deg(30);
  two.set_rays(1001);
  EXPECT_THAT(std::string(store->SubmitJob(testing::FilmMaterial(), two).status().message()),
              StartsWith("plan.rays: must be in [1, 1000], got 1001"));
  two.set_rays(1000);
  proto::Material layers = testing::FilmMaterial();
  for (int i = 0; i < 2; ++i) *layers.add_layers() = layers.layers(0);
  EXPECT_THAT(std::string(store->SubmitJob(layers, two).status().message()),
              StartsWith("material.layers: at most 2 layers, got 3"));
  proto::Material spheres;
  proto::Layer* l = spheres.add_layers();
  l->set_index(1.5);
  l->set_thickness_um(20);
  l->mutable_spheres()->set_diameter_um(1);
  l->mutable_spheres()->set_index(2);
  l->mutable_spheres()->set_count(11);
  EXPECT_THAT(std::string(store->SubmitJob(spheres, two).status().message()),
              StartsWith("material.layers[0].spheres.count: at most 10 spheres per tile"));
  l->mutable_spheres()->set_count(10);
  EXPECT_TRUE(store->SubmitJob(spheres, two).ok());

  const std::string a = *store->RegisterWorker("a", 1);
  const std::string b = *store->RegisterWorker("b", 1);
  // Both hold leases, so neither registration can make room (issue 27: an idle one would).
  ASSERT_TRUE(store->LeaseTask(a)->has_value());
  ASSERT_TRUE(store->LeaseTask(b)->has_value());
  absl::StatusOr<std::string> third = store->RegisterWorker("c", 1);
  EXPECT_EQ(third.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(third.status().message()), StartsWith("at most 2 registered workers"));
  Advance(120);  // the first two went quiet: room again
  EXPECT_TRUE(store->RegisterWorker("c", 1).ok());
}

TEST(HardenServiceTest, WatchStreamsAreCapped) {
  testing::ScratchDir dir;
  CoordinatorOptions o;
  o.data_dir = dir.path();
  o.max_watch_streams = 1;
  auto server = CoordinatorServer::Start(o);
  ASSERT_TRUE(server.ok()) << server.status();
  auto jobs = proto::JobService::NewStub((*server)->InProcessChannel());
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = testing::FilmMaterial();
    *req.mutable_plan() = testing::SmallPlan();
    ASSERT_TRUE(jobs->Submit(&ctx, req, &submitted).ok());
  }
  proto::WatchJobRequest req;
  req.set_job_id(submitted.job_id());
  grpc::ClientContext first_ctx;
  auto first = jobs->Watch(&first_ctx, req);
  proto::JobStatus st;
  ASSERT_TRUE(first->Read(&st));  // the first stream is open and holds its slot
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    auto second = jobs->Watch(&ctx, req);
    EXPECT_FALSE(second->Read(&st));
    const grpc::Status s = second->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(s.error_message(), StartsWith("at most 1 Watch streams at once"));
  }
  first_ctx.TryCancel();
  first->Finish();
  // The slot is given back when a stream ends.
  bool reopened = false;
  for (int i = 0; i < 50 && !reopened; ++i) {
    grpc::ClientContext ctx;
    auto again = jobs->Watch(&ctx, req);
    reopened = again->Read(&st);
    ctx.TryCancel();
    again->Finish();
    if (!reopened) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(reopened);
}

// B3: a merge that cannot be written on a full disk, where even its failure cannot be recorded
// at once, still ends the job (FAILED with the reason, watchers return); the failure is recorded
// once the disk has room. The full disk is RLIMIT_FSIZE: every write past a file's first byte
// fails with EFBIG, jobs.sqlite's write-ahead log included.
TEST_F(HardenTest, B3AMergeThatCannotBeWrittenFailsTheJobEvenWhenTheStoreCannotRecordIt) {
  struct rlimit saved {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  bool disk_full = false;
  auto store = Open(3, [&](JobStoreOptions& o) {
    o.before_recording_merge_failure = [&] {
      struct rlimit full = saved;
      full.rlim_cur = 1;
      disk_full = setrlimit(RLIMIT_FSIZE, &full) == 0;
    };
  });
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
  fs::create_directories(dir_.path() + "/jobs/" + job + ".db/occupied");  // the merge's write fails
  const std::string w = *store->RegisterWorker("w", 1);
  const uint64_t seen = store->ChangeCount();
  for (uint32_t i = 0; i < 3; ++i) {
    const proto::Task t = **store->LeaseTask(w);
    EXPECT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), i)));
  }
  ASSERT_TRUE(disk_full) << store->GetJob(job)->error();
  // Nothing could be written, yet the job is over and a watcher is woken.
  const proto::JobStatus st = *store->GetJob(job);
  EXPECT_EQ(st.state(), proto::FAILED);
  EXPECT_THAT(st.error(), StartsWith("merge: "));
  EXPECT_NE(store->WaitForChange(seen, 0), seen);
  EXPECT_EQ(store->ListJobs()->at(0).state(), proto::FAILED);
  store->SweepExpiredLeases().IgnoreError();  // still full: nothing can be recorded
  EXPECT_EQ(SqlInt(dir_.path() + "/jobs.sqlite",
                   "SELECT state = 'RUNNING' FROM jobs WHERE id = '" + job + "'"),
            1);

  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &saved), 0);  // room again
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(store->SweepExpiredLeases().ok());
  store.reset();
  fs::remove_all(dir_.path() + "/jobs/" + job + ".db");
  EXPECT_EQ(SqlInt(dir_.path() + "/jobs.sqlite",
                   "SELECT state = 'FAILED' AND error LIKE 'merge: %' FROM jobs WHERE id = '" +
                       job + "'"),
            1);
}

// The checks refuse no honest result: trees the tracer makes of every shipped preset (thin film,
// glass pane, rough interface, pigment spheres, platelets, absorbing glass, and the metals, flakes
// and complex films of issue 28, which a bound for real indices once refused) pass.
TEST(HardenCheckTest, RealTreesOfEveryKindOfMaterialPassTheCompletionCheck) {
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.add_theta_deg(75);
  plan.set_rays(150);
  plan = proto::WithDefaults(plan);
  worker::TraceOptions trace;
  trace.threads = 2;
  std::vector<std::string> presets;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(GONIO_SOURCE_DIR) + "/client/presets")) {
    if (e.path().extension() == ".textproto") presets.push_back(e.path().stem().string());
  }
  std::sort(presets.begin(), presets.end());
  EXPECT_GE(presets.size(), 25u);
  for (const std::string& name : presets) {
    const char* preset = name.c_str();
    absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
        std::string(GONIO_SOURCE_DIR) + "/client/presets/" + preset + ".textproto");
    ASSERT_TRUE(m.ok()) << m.status();
    for (uint32_t i = 0; i < 2; ++i) {
      absl::StatusOr<proto::CaptureTree> tree =
          worker::TraceTask(*m, plan, i, proto::IncidentDirections(plan)[i], trace);
      ASSERT_TRUE(tree.ok()) << preset << ": " << tree.status();
      const absl::Status s = storage::CheckCaptureTree(plan, i, *tree);
      EXPECT_TRUE(s.ok()) << preset << " task " << i << ": " << s;
      // And with the material's own limits (issue 27), which the coordinator applies.
      const absl::Status m_s = storage::CheckCaptureTree(*m, plan, i, *tree);
      EXPECT_TRUE(m_s.ok()) << preset << " task " << i << ": " << m_s;
      std::printf("%s theta %g: reflected[0] %.4f, flat-stack bound %.4f\n", preset,
                  tree->incident().theta_deg(), tree->energy().reflected(0),
                  storage::FlatStackReflectanceBound(*m, tree->incident().theta_deg()));
    }
  }
}

}  // namespace
}  // namespace gonio::server
