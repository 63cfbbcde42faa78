// Rounds of a target-error job in the job store (issue 31 item 2) across a restart: a store closed
// and opened again in the middle of a direction's rounds -- with a piece leased before and
// completed after -- resumes them and gives the bytes of a run without the restart.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "gonio/proto/material_io.h"
#include "gonio/worker/tracer.h"
#include "job_store.h"
#include "process.h"

namespace gonio::server {
namespace {

// Runs the job to the end, one piece at a time, closing and opening the store after
// `restart_after` leases (never when negative); returns the database's sha256 and the tasks
// the job ended with.
std::pair<std::string, uint32_t> Drive(const std::string& dir, int restart_after) {
  JobStoreOptions o;
  o.data_dir = dir;
  o.lease_seconds = 30;
  auto open = [&] {
    absl::StatusOr<std::unique_ptr<JobStore>> s = JobStore::Open(o);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? std::move(*s) : nullptr;
  };
  std::unique_ptr<JobStore> store = open();
  if (!store) return {};
  absl::StatusOr<proto::Material> m =
      proto::LoadMaterialFile(test_common::SourcePath("client/presets/paint-rough-3.textproto"));
  EXPECT_TRUE(m.ok()) << m.status();
  proto::SamplingPlan plan;
  plan.add_theta_deg(30);
  plan.set_rays(1024);
  plan.set_target_error(0.08);
  plan.set_wavelengths(4);
  absl::StatusOr<std::string> job = store->SubmitJob(*m, plan);
  EXPECT_TRUE(job.ok()) << job.status();
  absl::StatusOr<std::string> worker = store->RegisterWorker("w", 2);
  EXPECT_TRUE(worker.ok()) << worker.status();
  worker::TraceOptions trace;
  trace.threads = 2;
  for (int leases = 0; leases < 200; ++leases) {
    absl::StatusOr<std::optional<proto::Task>> task = store->LeaseTask(*worker);
    EXPECT_TRUE(task.ok()) << task.status();
    if (!task.ok() || !task->has_value()) break;
    const proto::Task& t = **task;
    EXPECT_GT(t.end_ray(), 0u);  // every task of the job is a piece of a round
    if (leases == restart_after) {
      store.reset();  // the coordinator stops with this piece leased
      store = open();
      if (!store) return {};
    }
    absl::StatusOr<proto::RoundPiece> piece = worker::TracePiece(
        t.material(), t.plan(), t.task_index(), t.incident(), t.first_ray(), t.end_ray(), trace);
    EXPECT_TRUE(piece.ok()) << piece.status();
    if (!piece.ok()) return {};
    absl::StatusOr<bool> done = store->CompleteTask(*worker, t.lease_id(), {}, &*piece);
    EXPECT_TRUE(done.ok() && *done) << done.status();
  }
  absl::StatusOr<proto::JobStatus> st = store->GetJob(*job);
  EXPECT_TRUE(st.ok()) << st.status();
  if (!st.ok()) return {};
  EXPECT_EQ(st->state(), proto::SUCCEEDED) << st->error();
  absl::StatusOr<JobArtifact> a = store->GetArtifact(*job);
  EXPECT_TRUE(a.ok()) << a.status();
  return {a.ok() ? a->sha256 : "", st->tasks_total()};
}

TEST(RoundsStore, ARestartMidRoundsResumesThemAndGivesTheSameBytes) {
  test_common::TempDir plain("gonio-rounds-plain"), restarted("gonio-rounds-restart");
  const auto [want, tasks] = Drive(plain.path(), -1);
  ASSERT_FALSE(want.empty());
  ASSERT_GE(tasks, 3u);  // three pieces or more: rounds after the first
  const auto [got, tasks_again] = Drive(restarted.path(), 2);
  EXPECT_EQ(got, want);
  EXPECT_EQ(tasks_again, tasks);
}

}  // namespace
}  // namespace gonio::server
