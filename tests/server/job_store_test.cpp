// The job store's job/task/lease logic, driven without gRPC and with a fake clock.
#include "job_store.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "gmock/gmock.h"
#include "gonio/storage/database.h"
#include "gtest/gtest.h"
#include "sql_util.h"
#include "sqlite_db.h"
#include "test_util.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

class JobStoreTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobStore> Open(int max_attempts = 3, double group_commit_ms = 2.0) {
    JobStoreOptions o;
    o.data_dir = dir_.path();
    o.lease_seconds = 10;
    o.max_task_attempts = max_attempts;
    o.group_commit_ms = group_commit_ms;
    o.now_ms = [this] { return now_ms_.load(); };
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(o);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }
  std::string Submit(JobStore& store) {
    absl::StatusOr<std::string> id = store.SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
    EXPECT_TRUE(id.ok()) << id.status();
    return id.value_or("");
  }
  std::string Register(JobStore& store, const std::string& name = "w") {
    absl::StatusOr<std::string> id = store.RegisterWorker(name, 2);
    EXPECT_TRUE(id.ok()) << id.status();
    return id.value_or("");
  }
  proto::Task Lease(JobStore& store, const std::string& worker) {
    absl::StatusOr<std::optional<proto::Task>> t = store.LeaseTask(worker);
    EXPECT_TRUE(t.ok()) << t.status();
    EXPECT_TRUE(t.ok() && t->has_value());
    return t.ok() && t->has_value() ? **t : proto::Task();
  }
  proto::JobStatus Status(JobStore& store, const std::string& job) {
    absl::StatusOr<proto::JobStatus> s = store.GetJob(job);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.value_or(proto::JobStatus());
  }
  void Advance(double seconds) { now_ms_ += static_cast<int64_t>(seconds * 1000); }

  testing::ScratchDir dir_;
  std::atomic<int64_t> now_ms_{1'700'000'000'000};
};

TEST_F(JobStoreTest, SubmitMakesOneQueuedTaskPerIncidentDirection) {
  auto store = Open();
  const std::string id = Submit(*store);
  EXPECT_THAT(id, StartsWith("j-"));
  EXPECT_EQ(id.size(), 14u);
  const proto::JobStatus st = Status(*store, id);
  EXPECT_EQ(st.state(), proto::QUEUED);
  EXPECT_EQ(st.tasks_total(), 3u);
  EXPECT_EQ(st.tasks_done(), 0u);
  EXPECT_EQ(st.material_name(), "test-film");
  EXPECT_LT(st.eta_seconds(), 0);
  EXPECT_EQ(store->GetJob("j-nope").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(JobStoreTest, LeasesInJobThenTaskOrderWithDefaultsApplied) {
  auto store = Open();
  const std::string first = Submit(*store);
  Advance(1);
  const std::string second = Submit(*store);
  const std::string w = Register(*store);
  for (const std::string& job : {first, second}) {
    for (uint32_t i = 0; i < 3; ++i) {
      const proto::Task t = Lease(*store, w);
      EXPECT_EQ(t.job_id(), job);
      EXPECT_EQ(t.task_index(), i);
      EXPECT_EQ(t.incident().theta_deg(), 30.0 * i);
      EXPECT_THAT(t.lease_id(), StartsWith("l-"));
      EXPECT_EQ(t.plan().seed(), proto::kDefaultSeed);  // stored after WithDefaults
      EXPECT_EQ(t.material().name(), "test-film");
    }
  }
  absl::StatusOr<std::optional<proto::Task>> none = store->LeaseTask(w);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(Status(*store, first).state(), proto::RUNNING);
  EXPECT_EQ(Status(*store, first).tasks_running(), 3u);
  EXPECT_EQ(store->LeaseTask("w-unknown").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(JobStoreTest, CompletingEveryTaskWritesTheDatabase) {
  auto store = Open();
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  std::vector<proto::Task> tasks;
  for (int i = 0; i < 3; ++i) tasks.push_back(Lease(*store, w));
  // Complete out of order: the merge must not care.
  for (int i : {2, 0, 1}) {
    Advance(2);
    absl::StatusOr<bool> ok =
        store->CompleteTask(w, tasks[i].lease_id(), testing::FakeTree(plan, i));
    ASSERT_TRUE(ok.ok()) << ok.status();
    EXPECT_TRUE(*ok);
    const proto::JobStatus st = Status(*store, job);
    if (i != 1) {
      EXPECT_EQ(st.state(), proto::RUNNING);
      EXPECT_GT(st.eta_seconds(), 0);
    }
  }
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  EXPECT_EQ(st.tasks_done(), 3u);
  EXPECT_EQ(st.eta_seconds(), 0);
  absl::StatusOr<JobArtifact> a = store->GetArtifact(job);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->path, (std::filesystem::path(dir_.path()) / "jobs" / (job + ".db")).string());
  EXPECT_EQ(a->bytes, std::filesystem::file_size(a->path));
  EXPECT_EQ(st.database_bytes(), a->bytes);
  EXPECT_EQ(a->records, 3u);
  EXPECT_EQ(*storage::FileSha256(a->path), a->sha256);
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(a->path);
  ASSERT_TRUE(db.ok()) << db.status();
  ASSERT_EQ(db->sphere.incident_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(db->sphere.incident(i).incident().theta_deg(), 30.0 * i);
    EXPECT_DOUBLE_EQ(db->sphere.incident(i).records(0).ratio(0), 0.1 * (i + 1));
  }
  absl::StatusOr<std::vector<proto::WorkerInfo>> workers = store->ListWorkers();
  ASSERT_TRUE(workers.ok());
  ASSERT_EQ(workers->size(), 1u);
  EXPECT_EQ((*workers)[0].tasks_completed(), 3u);
  EXPECT_FALSE((*workers)[0].busy());
}

// Group commit (issue 27): a lease and a completion are answered only once their batch is in
// the file, which another connection (a restarted coordinator) reads; a long delay makes an
// answer given before the commit show.
TEST_F(JobStoreTest, ALeaseAndACompletionAreInTheFileWhenAnswered) {
  auto store = Open(3, /*group_commit_ms=*/300);
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  const std::string file = (std::filesystem::path(dir_.path()) / "jobs.sqlite").string();
  const proto::Task t = Lease(*store, w);
  EXPECT_EQ(testing::SqlInt(file,
                            "SELECT COUNT(*) FROM tasks WHERE state = 'LEASED' AND "
                            "lease_id = '" +
                                t.lease_id() + "'"),
            1);
  const auto t0 = std::chrono::steady_clock::now();
  absl::StatusOr<bool> ok = store->CompleteTask(w, t.lease_id(), testing::FakeTree(plan, 0));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_TRUE(*ok);
  EXPECT_EQ(testing::SqlInt(file, "SELECT COUNT(*) FROM tasks WHERE state = 'DONE' AND idx = " +
                                      std::to_string(t.task_index())),
            1);
  EXPECT_EQ(testing::SqlInt(file, "SELECT COUNT(*) FROM task_results"), 1);
  EXPECT_EQ(testing::SqlInt(file, "SELECT tasks_done FROM jobs WHERE id = '" + job + "'"), 1);
  // It waited for the committer's delay, not longer than a few of them.
  EXPECT_GE(waited, 0.25);
  EXPECT_LT(waited, 3.0);
}

// Calls arriving together share a commit: 24 workers leasing and completing at once take far
// fewer commits than calls, and each completion still counts once.
TEST_F(JobStoreTest, ConcurrentCallsShareCommits) {
  auto store = Open(3, /*group_commit_ms=*/20);
  proto::SamplingPlan plan;
  for (int i = 0; i < 24; ++i) plan.add_theta_deg(2.5 * i);
  plan.set_rays(100);
  plan.set_wavelengths(4);
  absl::StatusOr<std::string> job = store->SubmitJob(testing::FilmMaterial(), plan);
  ASSERT_TRUE(job.ok()) << job.status();
  std::vector<std::string> workers;
  for (int i = 0; i < 24; ++i) workers.push_back(Register(*store, "w" + std::to_string(i)));
  const uint64_t commits0 = store->BatchesCommitted();
  std::atomic<int> accepted{0}, errors{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 24; ++i) {
    threads.emplace_back([&, i] {
      absl::StatusOr<std::optional<proto::Task>> t = store->LeaseTask(workers[i]);
      if (!t.ok() || !t->has_value()) {
        ++errors;
        return;
      }
      proto::CaptureTree tree = testing::FakeTree(plan, (*t)->task_index());
      for (int b = 0; b < tree.records(0).ratio_size(); ++b) {
        tree.mutable_records(0)->set_ratio(b, 0.05);  // plausible at every angle
      }
      testing::FillLedger(&tree);
      absl::StatusOr<bool> ok = store->CompleteTask(workers[i], (*t)->lease_id(), tree);
      if (ok.ok() && *ok) {
        ++accepted;
      } else {
        ++errors;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(accepted.load(), 24);
  const uint64_t commits = store->BatchesCommitted() - commits0;
  EXPECT_GE(commits, 2u);
  EXPECT_LE(commits, 24u) << "48 calls, " << commits << " commits";
  const proto::JobStatus st = Status(*store, *job);
  EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  EXPECT_EQ(st.tasks_done(), 24u);
}

TEST_F(JobStoreTest, DuplicateAndLateCompletionsAreIgnored) {
  auto store = Open();
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = Submit(*store);
  const std::string a = Register(*store, "a"), b = Register(*store, "b");
  const proto::Task t0 = Lease(*store, a);
  EXPECT_TRUE(*store->CompleteTask(a, t0.lease_id(), testing::FakeTree(plan, 0)));
  EXPECT_FALSE(*store->CompleteTask(a, t0.lease_id(), testing::FakeTree(plan, 0)));  // duplicate
  const proto::Task t1 = Lease(*store, a);
  EXPECT_FALSE(*store->CompleteTask(b, t1.lease_id(), testing::FakeTree(plan, 1)));  // not b's
  Advance(11);  // a's lease runs out; b gets the task again
  const proto::Task again = Lease(*store, b);
  EXPECT_EQ(again.task_index(), 1u);
  EXPECT_NE(again.lease_id(), t1.lease_id());
  EXPECT_FALSE(*store->CompleteTask(a, t1.lease_id(), testing::FakeTree(plan, 1)));  // late
  EXPECT_FALSE(*store->Heartbeat(a, t1.lease_id()));
  EXPECT_TRUE(*store->CompleteTask(b, again.lease_id(), testing::FakeTree(plan, 1)));
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.tasks_done(), 2u);
  EXPECT_EQ(st.state(), proto::RUNNING);
}

TEST_F(JobStoreTest, HeartbeatsKeepALeaseAndExpiryRequeues) {
  auto store = Open();
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  const proto::Task t = Lease(*store, w);
  for (int i = 0; i < 5; ++i) {  // 25 s of work on a 10 s lease, heartbeating every 5 s
    Advance(5);
    EXPECT_TRUE(*store->Heartbeat(w, t.lease_id()));
  }
  EXPECT_EQ(*store->SweepExpiredLeases(), 0);
  Advance(10.5);
  EXPECT_EQ(*store->SweepExpiredLeases(), 1);
  EXPECT_FALSE(*store->Heartbeat(w, t.lease_id()));
  EXPECT_EQ(Status(*store, job).tasks_running(), 0u);
  const proto::Task next = Lease(*store, w);
  EXPECT_EQ(next.task_index(), 0u);  // the re-queued task comes first again
  EXPECT_EQ(store->Heartbeat("w-unknown", next.lease_id()).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(JobStoreTest, ExpiringTooOftenFailsTheJob) {
  auto store = Open(/*max_attempts=*/2);
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  for (int attempt = 0; attempt < 2; ++attempt) {
    EXPECT_EQ(Lease(*store, w).task_index(), 0u);
    Advance(11);
    EXPECT_EQ(*store->SweepExpiredLeases(), 1);
  }
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.state(), proto::FAILED);
  EXPECT_EQ(st.error(), "task 0 (theta 0, phi 0): lease expired 2 times");
}

TEST_F(JobStoreTest, FailingTooOftenFailsTheJobWithTheReason) {
  auto store = Open(/*max_attempts=*/3);
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  const proto::Task t0 = Lease(*store, w);
  ASSERT_TRUE(
      store->CompleteTask(w, t0.lease_id(), testing::FakeTree(testing::SmallPlan(), 0)).ok());
  const proto::Task t1 = Lease(*store, w);
  ASSERT_TRUE(
      store->CompleteTask(w, t1.lease_id(), testing::FakeTree(testing::SmallPlan(), 1)).ok());
  for (int attempt = 1; attempt <= 3; ++attempt) {
    const proto::Task t = Lease(*store, w);
    ASSERT_EQ(t.task_index(), 2u);
    ASSERT_TRUE(store->FailTask(w, t.lease_id(), "embree: out of memory").ok());
    EXPECT_EQ(Status(*store, job).state(), attempt < 3 ? proto::RUNNING : proto::FAILED);
  }
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.error(), "task 2 (theta 60, phi 0): embree: out of memory");
  absl::StatusOr<std::optional<proto::Task>> none = store->LeaseTask(w);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(store->GetArtifact(job).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(JobStoreTest, AWrongResultCountsAsAFailedAttempt) {
  auto store = Open(/*max_attempts=*/1);
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  const proto::Task t = Lease(*store, w);
  EXPECT_FALSE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), 1)));
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.state(), proto::FAILED);
  EXPECT_THAT(st.error(), HasSubstr("invalid result: result is for task 1"));
}

TEST_F(JobStoreTest, CancelStopsLeasesAndHeartbeats) {
  auto store = Open();
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  const proto::Task t = Lease(*store, w);
  absl::StatusOr<proto::JobStatus> st = store->CancelJob(job);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->state(), proto::CANCELLED);
  EXPECT_EQ(st->tasks_running(), 0u);
  EXPECT_FALSE(*store->Heartbeat(w, t.lease_id()));
  EXPECT_FALSE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), 0)));
  absl::StatusOr<std::optional<proto::Task>> none = store->LeaseTask(w);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_TRUE(store->CancelJob(job).ok());  // idempotent
  EXPECT_EQ(store->CancelJob("j-000000000000").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(JobStoreTest, RestartResumesUnfinishedJobs) {
  std::string job, w, lease;
  {
    auto store = Open();
    job = Submit(*store);
    w = Register(*store);
    const proto::Task t0 = Lease(*store, w);
    ASSERT_TRUE(*store->CompleteTask(w, t0.lease_id(), testing::FakeTree(testing::SmallPlan(), 0)));
    lease = Lease(*store, w).lease_id();  // task 1 leased when the coordinator goes down
  }
  auto store = Open();
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.state(), proto::RUNNING);
  EXPECT_EQ(st.tasks_done(), 1u);
  EXPECT_EQ(st.tasks_running(), 1u);
  // The lease survived the restart: the same worker carries on with task 1.
  EXPECT_TRUE(*store->Heartbeat(w, lease));
  EXPECT_EQ(Lease(*store, w).task_index(), 2u);
  EXPECT_TRUE(*store->CompleteTask(w, lease, testing::FakeTree(testing::SmallPlan(), 1)));
  absl::StatusOr<std::vector<proto::JobStatus>> jobs = store->ListJobs();
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 1u);
  EXPECT_EQ((*jobs)[0].tasks_done(), 2u);
}

TEST_F(JobStoreTest, AMergeFailureFailsTheJobNotTheStore) {
  auto store = Open();
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  // Results are checked when they arrive (a tree with a cell twice fails its attempt, see
  // harden_test), so the merge fails here by its write: a directory holds the database's path.
  const std::string out = dir_.path() + "/jobs/" + job + ".db";
  std::filesystem::create_directories(out + "/occupied");
  for (uint32_t i = 0; i < 3; ++i) {
    const proto::Task t = Lease(*store, w);
    EXPECT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(plan, i)));
  }
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.state(), proto::FAILED);
  EXPECT_THAT(st.error(), StartsWith("merge: "));
  EXPECT_THAT(st.error(), HasSubstr(job + ".db"));
  EXPECT_FALSE(std::filesystem::is_regular_file(out));
  std::filesystem::remove_all(out);
  Submit(*store);  // still usable
}

TEST_F(JobStoreTest, OneStorePerDataDirectory) {
  auto store = Open();
  JobStoreOptions o;
  o.data_dir = dir_.path();
  EXPECT_EQ(JobStore::Open(o).status().code(), absl::StatusCode::kFailedPrecondition);
  store.reset();
  EXPECT_TRUE(JobStore::Open(o).ok());
}

TEST_F(JobStoreTest, BadInputIsInvalidArgumentNamingTheField) {
  auto store = Open();
  proto::SamplingPlan plan = testing::SmallPlan();
  plan.set_rays(0);
  absl::StatusOr<std::string> id = store->SubmitJob(testing::FilmMaterial(), plan);
  EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(id.status().message()), StartsWith("plan.rays: "));

  proto::Material m = testing::FilmMaterial();
  m.mutable_layers(0)->set_thickness_um(-1);
  id = store->SubmitJob(m, testing::SmallPlan());
  EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(id.status().message()), StartsWith("material.layers[0].thickness_um: "));
  EXPECT_TRUE(store->ListJobs()->empty());
}

}  // namespace
}  // namespace gonio::server

// Issue 14: a worker leaving on SIGTERM hands its task back; re-queued at once, the attempt not
// counted, so any number of hand-backs never fails the job.
namespace gonio::server {
namespace {

TEST_F(JobStoreTest, AHandedBackTaskIsRequeuedAtOnceWithoutUsingAnAttempt) {
  auto store = Open(/*max_attempts=*/2);
  const std::string job = Submit(*store);
  const std::string w = Register(*store);
  for (int i = 0; i < 5; ++i) {
    const proto::Task t = Lease(*store, w);
    ASSERT_EQ(t.task_index(), 0u);
    EXPECT_EQ(Status(*store, job).tasks_running(), 1u);
    ASSERT_TRUE(store->FailTask(w, t.lease_id(), "worker stopping", /*released=*/true).ok());
    const proto::JobStatus st = Status(*store, job);
    EXPECT_EQ(st.state(), proto::RUNNING) << st.error();
    EXPECT_EQ(st.tasks_running(), 0u);
    // The lease is gone: a late completion of it is refused.
    EXPECT_FALSE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), 0)));
  }
  // A real failure still counts: two of them fail the job.
  for (int attempt = 1; attempt <= 2; ++attempt) {
    const proto::Task t = Lease(*store, w);
    ASSERT_TRUE(store->FailTask(w, t.lease_id(), "embree: out of memory").ok());
  }
  EXPECT_EQ(Status(*store, job).state(), proto::FAILED);
}

// The counters kept in the jobs row agree with the task rows through leases, expiries, failures,
// completions and a restart.
TEST_F(JobStoreTest, JobCountersMatchTheTaskRows) {
  std::string job, w;
  {
    auto store = Open();
    job = Submit(*store);
    w = Register(*store);
    const proto::Task a = Lease(*store, w);
    const proto::Task b = Lease(*store, w);
    EXPECT_EQ(Status(*store, job).tasks_running(), 2u);
    ASSERT_TRUE(store->FailTask(w, b.lease_id(), "flaky").ok());
    EXPECT_EQ(Status(*store, job).tasks_running(), 1u);
    Advance(11);  // a's lease expires
    ASSERT_EQ(*store->SweepExpiredLeases(), 1);
    proto::JobStatus st = Status(*store, job);
    EXPECT_EQ(st.tasks_running(), 0u);
    EXPECT_EQ(st.tasks_done(), 0u);
    const proto::Task c = Lease(*store, w);
    Advance(4);
    ASSERT_TRUE(*store->CompleteTask(w, c.lease_id(),
                                     testing::FakeTree(testing::SmallPlan(), c.task_index())));
    st = Status(*store, job);
    EXPECT_EQ(st.tasks_done(), 1u);
    EXPECT_EQ(st.tasks_running(), 0u);
    // ETA: one task took 4 s, two are left, none running.
    EXPECT_NEAR(st.eta_seconds(), 8.0, 1e-9);
    (void)a;
  }
  auto store = Open();
  const proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.tasks_total(), 3u);
  EXPECT_EQ(st.tasks_done(), 1u);
  for (int i = 0; i < 2; ++i) {
    const proto::Task t = Lease(*store, w);
    ASSERT_TRUE(*store->CompleteTask(w, t.lease_id(),
                                     testing::FakeTree(testing::SmallPlan(), t.task_index())));
  }
  EXPECT_EQ(Status(*store, job).state(), proto::SUCCEEDED) << Status(*store, job).error();
}

}  // namespace
}  // namespace gonio::server

// A store written before issue 14 (schema 1: results inside the task rows, no counters) opens,
// is migrated, and its jobs finish.

namespace gonio::server {
namespace {

TEST_F(JobStoreTest, ASchemaOneStoreIsMigrated) {
  const proto::SamplingPlan plan = proto::WithDefaults(testing::SmallPlan());
  {
    auto db = Database::Open(dir_.path() + "/jobs.sqlite");
    ASSERT_TRUE(db.ok()) << db.status();
    ASSERT_TRUE((*db)
                    ->Exec(R"sql(
CREATE TABLE jobs (id TEXT PRIMARY KEY, state TEXT NOT NULL, material BLOB NOT NULL,
  plan BLOB NOT NULL, material_name TEXT NOT NULL, error TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL, updated_ms INTEGER NOT NULL, database_path TEXT, sha256 TEXT,
  database_bytes INTEGER NOT NULL DEFAULT 0, records INTEGER NOT NULL DEFAULT 0);
CREATE TABLE tasks (job_id TEXT NOT NULL REFERENCES jobs(id), idx INTEGER NOT NULL,
  theta_deg REAL NOT NULL, phi_deg REAL NOT NULL, state TEXT NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0, expirations INTEGER NOT NULL DEFAULT 0, lease_id TEXT,
  worker_id TEXT, lease_expiry_ms INTEGER, leased_ms INTEGER, done_ms INTEGER, result BLOB,
  last_error TEXT NOT NULL DEFAULT '', PRIMARY KEY (job_id, idx));
CREATE TABLE workers (id TEXT PRIMARY KEY, name TEXT NOT NULL, threads INTEGER NOT NULL,
  registered_ms INTEGER NOT NULL, last_seen_ms INTEGER NOT NULL,
  tasks_completed INTEGER NOT NULL DEFAULT 0);
PRAGMA user_version = 1;)sql")
                    .ok());
    auto job = (*db)->Prepare(
        "INSERT INTO jobs (id, state, material, plan, material_name, created_ms, updated_ms) "
        "VALUES ('j-000000000001', 'RUNNING', ?, ?, 'test-film', 1, 1)");
    ASSERT_TRUE(job.ok());
    job->BindBlob(1, testing::FilmMaterial().SerializeAsString())
        .BindBlob(2, plan.SerializeAsString());
    ASSERT_TRUE(job->Run().ok());
    for (int i = 0; i < 3; ++i) {
      auto t = (*db)->Prepare(
          "INSERT INTO tasks (job_id, idx, theta_deg, phi_deg, state, attempts, leased_ms, "
          "done_ms, result) VALUES ('j-000000000001', ?, ?, 0, ?, ?, 1000, 3000, ?)");
      ASSERT_TRUE(t.ok());
      t->Bind(1, int64_t(i)).Bind(2, 30.0 * i).Bind(3, i < 2 ? "DONE" : "QUEUED");
      t->Bind(4, int64_t(i < 2 ? 1 : 0));
      if (i < 2) {
        t->BindBlob(5, testing::FakeTree(plan, i).SerializeAsString());
      } else {
        t->BindNull(5);
      }
      ASSERT_TRUE(t->Run().ok());
    }
  }
  auto store = Open();
  ASSERT_NE(store, nullptr);
  const std::string job = "j-000000000001";
  proto::JobStatus st = Status(*store, job);
  EXPECT_EQ(st.tasks_total(), 3u);
  EXPECT_EQ(st.tasks_done(), 2u);
  EXPECT_EQ(st.tasks_running(), 0u);
  EXPECT_NEAR(st.eta_seconds(), 2.0, 1e-9);  // 2 s per task, one left, none running
  const std::string w = Register(*store);
  const proto::Task t = Lease(*store, w);
  EXPECT_EQ(t.task_index(), 2u);
  ASSERT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(plan, 2)));
  st = Status(*store, job);
  ASSERT_EQ(st.state(), proto::SUCCEEDED) << st.error();
  absl::StatusOr<JobArtifact> a = store->GetArtifact(job);
  ASSERT_TRUE(a.ok());
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(a->path);
  ASSERT_TRUE(db.ok()) << db.status();
  ASSERT_EQ(db->sphere.incident_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(db->sphere.incident(i).records(0).ratio(0), 0.1 * (i + 1));
  }
}

}  // namespace
}  // namespace gonio::server
