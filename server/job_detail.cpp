// JobStore::GetJobDetail and JobStore::RetryJob (issue 15): what the dashboard's job page shows
// and its retry button. Kept apart from job_store.cpp, which owns the job's life cycle.
#include <string>

#include "absl/strings/str_cat.h"
#include "job_store.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {

absl::StatusOr<proto::JobDetail> JobStore::GetJobDetail(const std::string& job_id) {
  std::lock_guard lock(mu_);
  proto::JobDetail d;
  GONIO_ASSIGN_OR_RETURN(st, StatusLocked(job_id, Now()));
  *d.mutable_status() = std::move(st);
  GONIO_ASSIGN_OR_RETURN(j, db_->Prepare("SELECT material, plan FROM jobs WHERE id = ?"));
  j.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, j.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  if (!d.mutable_material()->ParseFromString(j.Blob(0)) ||
      !d.mutable_plan()->ParseFromString(j.Blob(1))) {
    return absl::DataLossError(
        absl::StrCat("job ", job_id, ": stored material or plan unreadable"));
  }
  GONIO_ASSIGN_OR_RETURN(
      t, db_->Prepare("SELECT idx, theta_deg, phi_deg, state, attempts, expirations, last_error, "
                      "worker_id, leased_ms, done_ms FROM tasks WHERE job_id = ? ORDER BY idx"));
  t.Bind(1, job_id);
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(trow, t.Step());
    if (!trow) break;
    proto::TaskInfo* info = d.add_tasks();
    info->set_index(static_cast<uint32_t>(t.Int(0)));
    info->mutable_incident()->set_theta_deg(t.Double(1));
    info->mutable_incident()->set_phi_deg(t.Double(2));
    info->set_state(t.Text(3));
    info->set_attempts(static_cast<uint32_t>(t.Int(4)));
    info->set_expirations(static_cast<uint32_t>(t.Int(5)));
    info->set_last_error(t.Text(6));
    info->set_worker_id(t.Text(7));
    info->set_leased_unix_ms(t.IsNull(8) ? 0 : t.Int(8));
    info->set_done_unix_ms(t.IsNull(9) ? 0 : t.Int(9));
  }
  return d;
}

absl::StatusOr<proto::JobStatus> JobStore::RetryJob(const std::string& job_id) {
  absl::StatusOr<proto::JobStatus> out;
  bool merge_again = false;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(st, StatusLocked(job_id, now));
    if (st.state() != proto::FAILED && st.state() != proto::CANCELLED) {
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " is ", proto::JobState_Name(st.state()),
                       ": only a FAILED or CANCELLED job can be retried"));
    }
    if (st.tasks_done() >= st.tasks_total()) {
      // Issue 27: a merge that failed (a full disk) is run again from the kept results.
      if (st.state() != proto::FAILED || st.error().rfind("merge: ", 0) != 0) {
        return absl::FailedPreconditionError(
            absl::StrCat("job ", job_id,
                         " has all its tasks done and did not fail in its merge: submit it "
                         "again"));
      }
      merge_again = true;
    }
    GONIO_ASSIGN_OR_RETURN(
        u, db_->Prepare("UPDATE tasks SET state = 'QUEUED', attempts = 0, expirations = 0, "
                        "last_error = '', lease_id = NULL, lease_expiry_ms = NULL "
                        "WHERE job_id = ? AND state != 'DONE'"));
    u.Bind(1, job_id);
    GONIO_RETURN_IF_ERROR(u.Run());
    GONIO_ASSIGN_OR_RETURN(
        j, db_->Prepare("UPDATE jobs SET state = CASE WHEN tasks_done > 0 THEN 'RUNNING' ELSE "
                        "'QUEUED' END, error = '', tasks_leased = 0, updated_ms = ? WHERE id = ?"));
    j.Bind(1, now).Bind(2, job_id);
    GONIO_RETURN_IF_ERROR(j.Run());
    held_failures_.erase(job_id);
    out = StatusLocked(job_id, now);
    GONIO_RETURN_IF_ERROR(tx->Commit());
  }
  Bump();
  spdlog::info("job {} retried{}", job_id, merge_again ? ": merging its results again" : "");
  if (merge_again) {
    FinalizeJob(job_id);  // its outcome, SUCCEEDED or FAILED again, is the job's state
    return GetJob(job_id);
  }
  return out;
}

}  // namespace gonio::server
