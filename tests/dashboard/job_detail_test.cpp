// JobStore::GetJobDetail and JobStore::RetryJob (server/job_detail.cpp, issue 15), driven without
// gRPC and with a fake clock, as tests/server/job_store_test.cpp drives the rest of the store.
#include <atomic>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "job_store.h"
#include "test_util.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;

class JobDetailTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobStore> Open() {
    JobStoreOptions o;
    o.data_dir = dir_.path();
    o.lease_seconds = 10;
    o.max_task_attempts = 2;
    o.now_ms = [this] { return now_ms_.load(); };
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(o);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }
  proto::Task Lease(JobStore& store, const std::string& worker) {
    absl::StatusOr<std::optional<proto::Task>> t = store.LeaseTask(worker);
    EXPECT_TRUE(t.ok() && t->has_value());
    return t.ok() && t->has_value() ? **t : proto::Task();
  }
  testing::ScratchDir dir_;
  std::atomic<int64_t> now_ms_{1'700'000'000'000};
};

TEST_F(JobDetailTest, DetailHasTheMaterialPlanAndEveryTasksState) {
  auto store = Open();
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), testing::SmallPlan(), "ann");
  const std::string w = *store->RegisterWorker("w", 1);
  const proto::Task t0 = Lease(*store, w);
  ASSERT_TRUE(store->FailTask(w, t0.lease_id(), "embree: out of memory").ok());
  const proto::Task again = Lease(*store, w);
  ASSERT_EQ(again.task_index(), 0u);
  absl::StatusOr<proto::JobDetail> d = store->GetJobDetail(job);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->status().state(), proto::RUNNING);
  EXPECT_EQ(d->material().name(), "test-film");
  EXPECT_EQ(d->plan().rays(), proto::WithDefaults(testing::SmallPlan()).rays());
  ASSERT_EQ(d->tasks_size(), 3);
  EXPECT_EQ(d->tasks(0).state(), "LEASED");
  EXPECT_EQ(d->tasks(0).attempts(), 2u);
  EXPECT_EQ(d->tasks(0).last_error(), "embree: out of memory");
  EXPECT_EQ(d->tasks(0).worker_id(), w);
  EXPECT_EQ(d->tasks(0).leased_unix_ms(), now_ms_.load());
  EXPECT_EQ(d->tasks(2).state(), "QUEUED");
  EXPECT_EQ(d->tasks(2).incident().theta_deg(), 60.0);
  EXPECT_EQ(store->GetJobDetail("j-000000000000").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(JobDetailTest, RetryQueuesAFailedJobsUnfinishedTasksAndKeepsTheDoneOnes) {
  auto store = Open();
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), plan);
  const std::string w = *store->RegisterWorker("w", 1);
  // Retrying a job that has not failed is refused.
  EXPECT_EQ(store->RetryJob(job).status().code(), absl::StatusCode::kFailedPrecondition);
  const proto::Task t0 = Lease(*store, w);
  ASSERT_TRUE(*store->CompleteTask(w, t0.lease_id(), testing::FakeTree(plan, 0)));
  for (int attempt = 0; attempt < 2; ++attempt) {
    const proto::Task t = Lease(*store, w);
    ASSERT_EQ(t.task_index(), 1u);
    ASSERT_TRUE(store->FailTask(w, t.lease_id(), "boom").ok());
  }
  ASSERT_EQ(store->GetJob(job)->state(), proto::FAILED);

  absl::StatusOr<proto::JobStatus> st = store->RetryJob(job);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->state(), proto::RUNNING);  // one task is DONE already
  EXPECT_EQ(st->error(), "");
  EXPECT_EQ(st->tasks_done(), 1u);
  absl::StatusOr<proto::JobDetail> d = store->GetJobDetail(job);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->tasks(0).state(), "DONE");
  EXPECT_EQ(d->tasks(1).state(), "QUEUED");
  EXPECT_EQ(d->tasks(1).attempts(), 0u);
  EXPECT_EQ(d->tasks(1).last_error(), "");
  // The rest runs to the end with fresh attempts, and the job succeeds.
  for (uint32_t i : {1u, 2u}) {
    const proto::Task t = Lease(*store, w);
    ASSERT_EQ(t.task_index(), i);
    ASSERT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(plan, i)));
  }
  EXPECT_EQ(store->GetJob(job)->state(), proto::SUCCEEDED);
  EXPECT_THAT(std::string(store->RetryJob(job).status().message()),
              HasSubstr("only a FAILED or CANCELLED job can be retried"));
}

TEST_F(JobDetailTest, RetryOfACancelledJobDropsItsLeasesSoALateCompletionIsIgnored) {
  auto store = Open();
  const proto::SamplingPlan plan = testing::SmallPlan();
  const std::string job = *store->SubmitJob(testing::FilmMaterial(), plan);
  const std::string w = *store->RegisterWorker("w", 1);
  const proto::Task t0 = Lease(*store, w);
  ASSERT_TRUE(store->CancelJob(job).ok());
  absl::StatusOr<proto::JobStatus> st = store->RetryJob(job);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->state(), proto::QUEUED);
  EXPECT_EQ(st->tasks_running(), 0u);
  // The old lease is gone: its completion is ignored, and the task is leased afresh.
  absl::StatusOr<bool> late = store->CompleteTask(w, t0.lease_id(), testing::FakeTree(plan, 0));
  ASSERT_TRUE(late.ok());
  EXPECT_FALSE(*late);
  for (uint32_t i = 0; i < 3; ++i) {
    const proto::Task t = Lease(*store, w);
    ASSERT_EQ(t.task_index(), i);
    ASSERT_TRUE(*store->CompleteTask(w, t.lease_id(), testing::FakeTree(plan, i)));
  }
  EXPECT_EQ(store->GetJob(job)->state(), proto::SUCCEEDED);
}

}  // namespace
}  // namespace gonio::server
