// Issue 13's operations items in the job store, without gRPC and with a fake clock: the attempt
// log (every outcome, a restart, the schema-2 migration), priorities in the lease order, the
// metrics' gauges and counters, and the text exposition format.
#include <atomic>
#include <cstring>
#include <limits>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "job_store.h"
#include "metrics.h"
#include "sqlite_db.h"
#include "test_util.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;

class JobOpsTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobStore> Open(int max_attempts = 5) {
    JobStoreOptions o;
    o.data_dir = dir_.path();
    o.lease_seconds = 10;
    o.max_task_attempts = max_attempts;
    o.now_ms = [this] { return now_ms_.load(); };
    o.metrics = &metrics_;
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(o);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }
  std::string Submit(JobStore& store, int priority = 0) {
    absl::StatusOr<std::string> id =
        store.SubmitJob(testing::FilmMaterial(), testing::SmallPlan(), "", priority);
    EXPECT_TRUE(id.ok()) << id.status();
    return id.value_or("");
  }
  proto::Task Lease(JobStore& store, const std::string& worker) {
    absl::StatusOr<std::optional<proto::Task>> t = store.LeaseTask(worker);
    EXPECT_TRUE(t.ok()) << t.status();
    EXPECT_TRUE(t.ok() && t->has_value());
    return t.ok() && t->has_value() ? **t : proto::Task();
  }
  proto::JobLogs Logs(JobStore& store, const std::string& job,
                      std::optional<uint32_t> task = std::nullopt) {
    absl::StatusOr<proto::JobLogs> logs = store.JobLogs(job, task);
    EXPECT_TRUE(logs.ok()) << logs.status();
    return logs.value_or(proto::JobLogs());
  }
  void Advance(double seconds) { now_ms_ += static_cast<int64_t>(seconds * 1000); }

  testing::ScratchDir dir_;
  Metrics metrics_;
  std::atomic<int64_t> now_ms_{1'700'000'000'000};
};

TEST_F(JobOpsTest, TheAttemptLogKeepsEveryOutcomeAcrossARestart) {
  const proto::SamplingPlan plan = testing::SmallPlan();
  const int64_t t0 = now_ms_;
  std::string job, other, w;
  {
    auto store = Open();
    job = Submit(*store);
    w = *store->RegisterWorker("alpha", 2);
    // Task 0: succeeds after 2 s.
    const proto::Task a = Lease(*store, w);
    ASSERT_EQ(a.task_index(), 0u);
    Advance(2);
    ASSERT_TRUE(*store->CompleteTask(w, a.lease_id(), testing::FakeTree(plan, 0)));
    // Task 1: fails, expires, is refused, then is handed back.
    proto::Task b = Lease(*store, w);
    ASSERT_EQ(b.task_index(), 1u);
    Advance(1);
    ASSERT_TRUE(store->FailTask(w, b.lease_id(), "embree: out of memory").ok());
    b = Lease(*store, w);
    Advance(11);
    ASSERT_EQ(*store->SweepExpiredLeases(), 1);
    b = Lease(*store, w);
    EXPECT_FALSE(*store->CompleteTask(w, b.lease_id(), testing::FakeTree(plan, 2)));
    b = Lease(*store, w);
    ASSERT_TRUE(store->FailTask(w, b.lease_id(), "worker stopping", /*released=*/true).ok());
    // Task 1 leased again when the coordinator goes down.
    b = Lease(*store, w);
    ASSERT_EQ(b.task_index(), 1u);
    // Another job, cancelled while its first task runs.
    other = Submit(*store);
    const proto::Task c = Lease(*store, w);
    ASSERT_EQ(c.job_id(), job);  // task 2 of the older job first
    const proto::Task d = Lease(*store, w);
    ASSERT_EQ(d.job_id(), other);
    ASSERT_TRUE(store->CancelJob(other).ok());
  }
  Advance(3);
  auto store = Open();
  const proto::JobLogs logs = Logs(*store, job);
  EXPECT_EQ(logs.job_id(), job);
  ASSERT_EQ(logs.tasks_size(), 3);
  const proto::TaskLog& t0log = logs.tasks(0);
  EXPECT_EQ(t0log.state(), "DONE");
  ASSERT_EQ(t0log.attempts_size(), 1);
  EXPECT_EQ(t0log.attempts(0).attempt(), 1u);
  EXPECT_EQ(t0log.attempts(0).worker_id(), w);
  EXPECT_EQ(t0log.attempts(0).worker_name(), "alpha");
  EXPECT_EQ(t0log.attempts(0).started_unix_ms(), t0);
  EXPECT_EQ(t0log.attempts(0).ended_unix_ms(), t0 + 2000);
  EXPECT_EQ(t0log.attempts(0).outcome(), proto::ATTEMPT_SUCCEEDED);

  const proto::TaskLog& t1log = logs.tasks(1);
  EXPECT_EQ(t1log.task_index(), 1u);
  EXPECT_EQ(t1log.incident().theta_deg(), 30.0);
  EXPECT_EQ(t1log.state(), "LEASED");
  ASSERT_EQ(t1log.attempts_size(), 5);
  const proto::AttemptOutcome want[] = {proto::ATTEMPT_FAILED, proto::ATTEMPT_EXPIRED,
                                        proto::ATTEMPT_REFUSED, proto::ATTEMPT_RELEASED,
                                        proto::ATTEMPT_RUNNING};
  for (int i = 0; i < 5; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(t1log.attempts(i).attempt(), uint32_t(i + 1));
    EXPECT_EQ(t1log.attempts(i).outcome(), want[i]);
    EXPECT_EQ(t1log.attempts(i).worker_name(), "alpha");
    EXPECT_GE(t1log.attempts(i).started_unix_ms(), t0 + 2000);
    if (i < 4) {
      EXPECT_GE(t1log.attempts(i).ended_unix_ms(), t1log.attempts(i).started_unix_ms());
    }
  }
  EXPECT_EQ(t1log.attempts(0).message(), "embree: out of memory");
  EXPECT_EQ(t1log.attempts(0).ended_unix_ms() - t1log.attempts(0).started_unix_ms(), 1000);
  EXPECT_EQ(t1log.attempts(1).message(), "lease expired 1 time");
  EXPECT_THAT(t1log.attempts(2).message(), HasSubstr("invalid result: result is for task 2"));
  EXPECT_THAT(t1log.attempts(2).message(), HasSubstr("alpha"));
  EXPECT_EQ(t1log.attempts(3).message(), "worker stopping");
  EXPECT_EQ(t1log.attempts(4).ended_unix_ms(), 0);  // survived the restart, still running

  // One task only; the cancelled job's attempt.
  const proto::JobLogs only = Logs(*store, job, 1);
  ASSERT_EQ(only.tasks_size(), 1);
  EXPECT_EQ(only.tasks(0).attempts_size(), 5);
  const proto::JobLogs cancelled = Logs(*store, other);
  ASSERT_EQ(cancelled.tasks(0).attempts_size(), 1);
  EXPECT_EQ(cancelled.tasks(0).attempts(0).outcome(), proto::ATTEMPT_CANCELLED);
  EXPECT_EQ(cancelled.tasks(0).attempts(0).message(), "job cancelled");
  EXPECT_TRUE(cancelled.tasks(1).attempts().empty());

  // Unknown job, or a task past the job's: NOT_FOUND naming it.
  absl::StatusOr<proto::JobLogs> missing = store->JobLogs("j-000000000000");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("j-000000000000"));
  absl::StatusOr<proto::JobLogs> past = store->JobLogs(job, 3);
  EXPECT_EQ(past.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(past.status().message(), HasSubstr("task: job " + job + " has 3 task(s)"));

  // A job failed through one task ends the attempts of the others as cancelled.
  const std::string doomed = Submit(*store);
  const std::string w2 = *store->RegisterWorker("beta", 1);
  ASSERT_TRUE(store->CancelJob(job).ok());  // out of the way
  const proto::Task x = Lease(*store, w2);
  const proto::Task y = Lease(*store, w2);
  ASSERT_EQ(x.job_id(), doomed);
  ASSERT_EQ(y.job_id(), doomed);
  for (int i = 0; i < 5; ++i) {
    const proto::Task z = i == 0 ? x : Lease(*store, w2);
    ASSERT_EQ(z.task_index(), 0u);
    ASSERT_TRUE(store->FailTask(w2, z.lease_id(), "bad").ok());
  }
  const proto::JobLogs d = Logs(*store, doomed);
  ASSERT_EQ(d.tasks(0).attempts_size(), 5);
  EXPECT_EQ(d.tasks(0).attempts(4).outcome(), proto::ATTEMPT_FAILED);
  ASSERT_EQ(d.tasks(1).attempts_size(), 1);
  EXPECT_EQ(d.tasks(1).attempts(0).outcome(), proto::ATTEMPT_CANCELLED);
  EXPECT_THAT(d.tasks(1).attempts(0).message(), HasSubstr("job failed: task 0"));

  // The counters saw the same (the second store's lifetime and the first's: one Metrics).
  EXPECT_EQ(metrics_.Attempts("succeeded"), 1);
  EXPECT_EQ(metrics_.Attempts("expired"), 1);
  EXPECT_EQ(metrics_.Attempts("refused"), 1);
  EXPECT_EQ(metrics_.Attempts("released"), 1);
  EXPECT_EQ(metrics_.Attempts("failed"), 6);
  // other's task 0, job's tasks 1 and 2 (cancelled), doomed's task 1
  EXPECT_EQ(metrics_.Attempts("cancelled"), 4);
}

TEST_F(JobOpsTest, LeasesTakeTheHighestPriorityFirstThenTheOlderJob) {
  auto store = Open();
  const std::string low = Submit(*store, -5);
  Advance(1);
  const std::string mid_old = Submit(*store, 7);
  Advance(1);
  const std::string mid_new = Submit(*store, 7);
  Advance(1);
  const std::string plain = Submit(*store);
  EXPECT_EQ(store->GetJob(mid_old)->priority(), 7);
  EXPECT_EQ(store->GetJob(low)->priority(), -5);
  const std::string w = *store->RegisterWorker("w", 1);
  std::vector<std::string> order;
  for (int i = 0; i < 6; ++i) order.push_back(Lease(*store, w).job_id());
  EXPECT_EQ(order,
            (std::vector<std::string>{mid_old, mid_old, mid_old, mid_new, mid_new, mid_new}));
  // Raised above everything, the newest job goes next.
  absl::StatusOr<proto::JobStatus> raised = store->SetPriority(low, 100);
  ASSERT_TRUE(raised.ok()) << raised.status();
  EXPECT_EQ(raised->priority(), 100);
  EXPECT_EQ(Lease(*store, w).job_id(), low);
  ASSERT_TRUE(store->SetPriority(low, -100).ok());
  EXPECT_EQ(Lease(*store, w).job_id(), plain);

  for (int bad : {101, -101, 1 << 30}) {
    absl::Status s = store->SetPriority(plain, bad).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(s.message(), HasSubstr("priority: must be in [-100, 100]"));
    s = store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan(), "", bad).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(s.message(), HasSubstr("priority:"));
  }
  ASSERT_TRUE(store->CancelJob(plain).ok());
  EXPECT_EQ(store->SetPriority(plain, 3).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->SetPriority("j-000000000000", 3).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(JobOpsTest, GaugesCountJobsQueuedTasksAndLeases) {
  auto store = Open();
  const std::string a = Submit(*store);
  const std::string b = Submit(*store);
  const std::string w = *store->RegisterWorker("w", 1);
  const proto::Task t = Lease(*store, w);
  StoreGauges g = *store->ReadGauges();
  EXPECT_EQ(g.jobs_by_state["RUNNING"], 1);
  EXPECT_EQ(g.jobs_by_state["QUEUED"], 1);
  EXPECT_EQ(g.queued_tasks, 5);
  EXPECT_EQ(g.leased_tasks, 1);
  ASSERT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(testing::SmallPlan(), 0)));
  ASSERT_TRUE(store->CancelJob(b).ok());
  g = *store->ReadGauges();
  EXPECT_EQ(g.queued_tasks, 2);
  EXPECT_EQ(g.leased_tasks, 0);
  EXPECT_EQ(g.jobs_by_state["CANCELLED"], 1);
  const std::string text = metrics_.Render(g);
  EXPECT_THAT(text, HasSubstr("\ngonio_queued_tasks 2\n"));
  EXPECT_THAT(text, HasSubstr("\ngonio_jobs{state=\"CANCELLED\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("\ngonio_jobs_submitted_total 2\n"));
  EXPECT_THAT(text, HasSubstr("\ngonio_leases_total 1\n"));
  EXPECT_THAT(text, HasSubstr("\ngonio_task_seconds_count 1\n"));
  (void)a;
}

// A store written by schema 2 (no priorities, no attempt log) opens, keeps its jobs, and logs the
// attempt that was running when it was written.
TEST_F(JobOpsTest, ASchemaTwoStoreIsMigrated) {
  std::string job, w, lease;
  {
    auto store = Open();
    job = Submit(*store, 9);
    w = *store->RegisterWorker("old", 1);
    lease = Lease(*store, w).lease_id();
  }
  {
    auto db = Database::Open(dir_.path() + "/jobs.sqlite");
    ASSERT_TRUE(db.ok()) << db.status();
    ASSERT_TRUE(
        (*db)
            ->Exec("DROP INDEX jobs_lease_order; DROP INDEX jobs_active_lease_order; "
                   "DROP TABLE task_attempts; "
                   "ALTER TABLE jobs DROP COLUMN priority; "
                   "ALTER TABLE jobs DROP COLUMN sweep_id; "
                   // Schema 5's round pieces (issue 31) came after 2.
                   "ALTER TABLE tasks DROP COLUMN direction; ALTER TABLE tasks DROP COLUMN round; "
                   "ALTER TABLE tasks DROP COLUMN first_ray; "
                   "ALTER TABLE tasks DROP COLUMN end_ray; "
                   "PRAGMA user_version = 2;")
            .ok());
  }
  auto store = Open();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->GetJob(job)->priority(), 0);
  proto::JobLogs logs = Logs(*store, job);
  ASSERT_EQ(logs.tasks(0).attempts_size(), 1);
  EXPECT_EQ(logs.tasks(0).attempts(0).outcome(), proto::ATTEMPT_RUNNING);
  EXPECT_EQ(logs.tasks(0).attempts(0).worker_name(), "old");
  ASSERT_TRUE(*store->CompleteTask(w, lease, testing::FakeTree(testing::SmallPlan(), 0)));
  logs = Logs(*store, job);
  EXPECT_EQ(logs.tasks(0).attempts(0).outcome(), proto::ATTEMPT_SUCCEEDED);
  ASSERT_TRUE(store->SetPriority(job, 4).ok());
  EXPECT_EQ(store->GetJob(job)->priority(), 4);
}

// Sweep ids (issue 29): kept with a job and returned in its status; a bad one is refused naming
// the field; a store written by schema 3 (no sweep ids) opens with its jobs in no sweep.
TEST_F(JobOpsTest, SweepIdsAreKeptAndASchemaThreeStoreIsMigrated) {
  std::string old_job;
  {
    auto store = Open();
    old_job = *store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan());
  }
  {
    auto db = Database::Open(dir_.path() + "/jobs.sqlite");
    ASSERT_TRUE(db.ok()) << db.status();
    ASSERT_TRUE(
        (*db)
            ->Exec(
                "ALTER TABLE jobs DROP COLUMN sweep_id; "
                "ALTER TABLE tasks DROP COLUMN direction; ALTER TABLE tasks DROP COLUMN round; "
                "ALTER TABLE tasks DROP COLUMN first_ray; ALTER TABLE tasks DROP COLUMN end_ray; "
                "PRAGMA user_version = 3;")
            .ok());
  }
  auto store = Open();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->GetJob(old_job)->sweep_id(), "");
  absl::StatusOr<std::string> job =
      store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan(), "", 0, "s-0123abcd");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(store->GetJob(*job)->sweep_id(), "s-0123abcd");
  absl::StatusOr<std::string> bad =
      store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan(), "", 0, "s 1; DROP");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("sweep_id"), std::string::npos);
}

// Every line of the page is a comment or `name{labels} value`, every family has HELP and TYPE
// before its samples, a histogram's buckets are cumulative and end at its count.
TEST(MetricsTest, TheExpositionParsesAndCountersOnlyGrow) {
  Metrics m;
  m.RpcDone("/gonio.proto.JobService/Submit", "OK", 0.002);
  m.RpcDone("/gonio.proto.JobService/Submit", "INVALID_ARGUMENT", 0.02);
  m.RpcDone("/grpc.health.v1.Health/Check", "OK", 0.0001);
  m.AttemptEnded("succeeded", 1.5);
  m.AttemptEnded("succeeded", 700);  // past the last bound: only +Inf holds it
  m.AttemptEnded("failed", 0.1);
  m.MergeDone(0.3, true);
  CounterFamily c("x_total", "a \"quoted\" help", {"k"});
  c.Inc({"a\"b\\c\nd"}, 2);
  c.Inc({"a\"b\\c\nd"}, -5);  // ignored: counters never go down
  c.Inc({"a\"b\\c\nd"}, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(c.Value({"a\"b\\c\nd"}), 2);
  std::string text = m.Render(StoreGauges{{{"RUNNING", 1}}, 3, 1});
  c.Render(&text);
  EXPECT_THAT(text, HasSubstr("x_total{k=\"a\\\"b\\\\c\\nd\"} 2\n"));

  const std::regex sample(
      R"(([a-zA-Z_:][a-zA-Z0-9_:]*)(\{[a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*")"
      R"((,[a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*")*\})? (NaN|[+-]Inf|[-+]?[0-9.]+([eE][-+]?[0-9]+)?))");
  const std::regex meta(R"(# (HELP|TYPE) ([a-zA-Z_:][a-zA-Z0-9_:]*) .+)");
  std::map<std::string, std::string> types;
  std::set<std::string> helps;
  std::istringstream in(text);
  std::string line;
  int samples = 0;
  while (std::getline(in, line)) {
    std::smatch mm;
    if (line.rfind("#", 0) == 0) {
      ASSERT_TRUE(std::regex_match(line, mm, meta)) << line;
      if (mm[1] == "HELP") helps.insert(mm[2]);
      if (mm[1] == "TYPE") types[mm[2]] = line.substr(line.rfind(' ') + 1);
      continue;
    }
    ASSERT_TRUE(std::regex_match(line, mm, sample)) << line;
    std::string family = mm[1];
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
      const std::string base = family.substr(0, family.size() - std::strlen(suffix));
      if (family.size() > std::strlen(suffix) &&
          family.compare(family.size() - std::strlen(suffix), std::string::npos, suffix) == 0 &&
          types.count(base) && types[base] == "histogram") {
        family = base;
      }
    }
    EXPECT_TRUE(types.count(family)) << "no TYPE before " << line;
    EXPECT_TRUE(helps.count(family)) << "no HELP before " << line;
    ++samples;
  }
  EXPECT_GT(samples, 30);
  EXPECT_EQ(types["gonio_jobs"], "gauge");
  EXPECT_EQ(types["gonio_attempts_total"], "counter");
  EXPECT_EQ(types["gonio_rpc_seconds"], "histogram");
  EXPECT_THAT(text,
              HasSubstr("gonio_rpc_seconds_count{method=\"JobService/Submit\",code=\"OK\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("gonio_rpc_seconds_count{method=\"grpc.health.v1.Health/Check\","
                              "code=\"OK\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("gonio_task_seconds_bucket{le=\"1\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("gonio_task_seconds_bucket{le=\"2.5\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("gonio_task_seconds_bucket{le=\"600\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("gonio_task_seconds_bucket{le=\"+Inf\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("gonio_task_seconds_sum 701.5\n"));
  EXPECT_THAT(text, HasSubstr("gonio_attempts_total{outcome=\"failed\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("gonio_queued_tasks 3\n"));
  EXPECT_THAT(text, HasSubstr("gonio_jobs{state=\"QUEUED\"} 0\n"));
}

TEST(MetricsTest, CountersAreThreadSafe) {
  Metrics m;
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) m.AttemptEnded("succeeded", 0.01);
    });
  }
  std::string during;
  for (int i = 0; i < 20; ++i) during = m.Render(StoreGauges());  // scrapes while counting
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(m.Attempts("succeeded"), 80000);
  EXPECT_THAT(m.Render(StoreGauges()), HasSubstr("gonio_task_seconds_count 80000\n"));
}

}  // namespace
}  // namespace gonio::server
