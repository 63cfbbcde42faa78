// The operations side of the job store (issue 13): the attempt log, job priorities and the gauges
// of the metrics page. See server/job_store.h.
#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "job_store.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {
namespace {

proto::AttemptOutcome ParseOutcome(const std::string& s) {
  if (s == "running") return proto::ATTEMPT_RUNNING;
  if (s == "succeeded") return proto::ATTEMPT_SUCCEEDED;
  if (s == "failed") return proto::ATTEMPT_FAILED;
  if (s == "expired") return proto::ATTEMPT_EXPIRED;
  if (s == "refused") return proto::ATTEMPT_REFUSED;
  if (s == "cancelled") return proto::ATTEMPT_CANCELLED;
  if (s == "released") return proto::ATTEMPT_RELEASED;
  return proto::ATTEMPT_OUTCOME_UNSPECIFIED;
}

}  // namespace

absl::Status JobStore::CheckPriority(int priority) {
  if (priority < kMinPriority || priority > kMaxPriority) {
    return absl::InvalidArgumentError(absl::StrCat("priority: must be in [", kMinPriority, ", ",
                                                   kMaxPriority, "], got ", priority));
  }
  return absl::OkStatus();
}

absl::Status JobStore::StartAttemptLocked(const std::string& job_id, int idx,
                                          const std::string& lease_id, const std::string& worker_id,
                                          int64_t now) {
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare(
             "INSERT INTO task_attempts (job_id, idx, attempt, lease_id, worker_id, worker_name, "
             "started_ms) VALUES (?1, ?2, (SELECT IFNULL(MAX(attempt), 0) + 1 FROM task_attempts "
             "WHERE job_id = ?1 AND idx = ?2), ?3, ?4, "
             "IFNULL((SELECT name FROM workers WHERE id = ?4), ''), ?5) "
             "RETURNING attempt, worker_name"));
  q.Bind(1, job_id).Bind(2, int64_t(idx)).Bind(3, lease_id).Bind(4, worker_id).Bind(5, now);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::InternalError("task_attempts: insert returned nothing");
  spdlog::info("attempt started job={} task={} attempt={} worker={} worker_name='{}' lease={}",
               job_id, idx, q.Int(0), worker_id, q.Text(1), lease_id);
  GONIO_RETURN_IF_ERROR(q.Step().status());  // finish the statement
  if (options_.metrics != nullptr) options_.metrics->TaskLeased();
  return absl::OkStatus();
}

absl::Status JobStore::EndAttemptLocked(const std::string& lease_id, const char* outcome,
                                        const std::string& message, int64_t now) {
  if (lease_id.empty()) return absl::OkStatus();
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("UPDATE task_attempts SET ended_ms = ?, outcome = ?, message = ? "
                      "WHERE lease_id = ? AND outcome = 'running' "
                      "RETURNING job_id, idx, attempt, worker_id, worker_name, started_ms"));
  q.Bind(1, now).Bind(2, outcome).Bind(3, message).Bind(4, lease_id);
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) break;
    const double seconds = double(now - q.Int(5)) / 1000.0;
    spdlog::info(
        "attempt ended job={} task={} attempt={} worker={} worker_name='{}' outcome={} "
        "seconds={:.3f} message=\"{}\"",
        q.Text(0), q.Int(1), q.Int(2), q.Text(3), q.Text(4), outcome, seconds, message);
    if (options_.metrics != nullptr) options_.metrics->AttemptEnded(outcome, seconds);
  }
  return absl::OkStatus();
}

absl::Status JobStore::EndJobAttemptsLocked(const std::string& job_id, const std::string& message,
                                            int64_t now) {
  std::vector<std::string> leases;
  {
    GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT lease_id FROM task_attempts WHERE job_id = ? "
                                           "AND outcome = 'running'"));
    q.Bind(1, job_id);
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      leases.push_back(q.Text(0));
    }
  }
  for (const std::string& lease : leases) {
    GONIO_RETURN_IF_ERROR(EndAttemptLocked(lease, "cancelled", message, now));
  }
  return absl::OkStatus();
}

absl::StatusOr<proto::JobStatus> JobStore::SetPriority(const std::string& job_id, int priority) {
  GONIO_RETURN_IF_ERROR(CheckPriority(priority));
  absl::StatusOr<proto::JobStatus> out;
  int previous = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(st, StatusLocked(job_id, now));
    if (st.state() != proto::QUEUED && st.state() != proto::RUNNING) {
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " is already ", proto::JobState_Name(st.state()),
                       "; only a queued or running job's priority can change"));
    }
    previous = st.priority();
    GONIO_ASSIGN_OR_RETURN(u, db_->Prepare("UPDATE jobs SET priority = ? WHERE id = ?"));
    u.Bind(1, int64_t(priority)).Bind(2, job_id);
    GONIO_RETURN_IF_ERROR(u.Run());
    out = StatusLocked(job_id, now);
    GONIO_RETURN_IF_ERROR(tx->Commit());
  }
  Bump();
  spdlog::info("job priority changed job={} priority={} previous={}", job_id, priority, previous);
  return out;
}

absl::StatusOr<proto::JobLogs> JobStore::JobLogs(const std::string& job_id,
                                                 std::optional<uint32_t> task) {
  std::lock_guard lock(mu_);
  // One read transaction, so the tasks and their attempts are of the same moment.
  GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
  GONIO_ASSIGN_OR_RETURN(j, db_->Prepare("SELECT tasks_total FROM jobs WHERE id = ?"));
  j.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(jrow, j.Step());
  if (!jrow) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  const int64_t total = j.Int(0);
  if (task && int64_t(*task) >= total) {
    return absl::NotFoundError(absl::StrCat("task: job ", job_id, " has ", total,
                                            " task(s), numbered 0 to ", total - 1, "; no task ",
                                            *task));
  }
  const std::string only = task ? " AND idx = ?2" : "";
  proto::JobLogs logs;
  logs.set_job_id(job_id);
  {
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare(absl::StrCat("SELECT idx, theta_deg, phi_deg, state FROM tasks WHERE "
                                     "job_id = ?1",
                                     only, " ORDER BY idx")));
    q.Bind(1, job_id);
    if (task) q.Bind(2, int64_t(*task));
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      proto::TaskLog* t = logs.add_tasks();
      t->set_task_index(static_cast<uint32_t>(q.Int(0)));
      t->mutable_incident()->set_theta_deg(q.Double(1));
      t->mutable_incident()->set_phi_deg(q.Double(2));
      t->set_state(q.Text(3));
    }
  }
  GONIO_ASSIGN_OR_RETURN(
      a, db_->Prepare(absl::StrCat(
             "SELECT idx, attempt, worker_id, worker_name, started_ms, IFNULL(ended_ms, 0), "
             "outcome, message FROM task_attempts WHERE job_id = ?1",
             only, " ORDER BY idx, attempt")));
  a.Bind(1, job_id);
  if (task) a.Bind(2, int64_t(*task));
  int t = 0;  // tasks and attempts come in the same order: walk both once
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(row, a.Step());
    if (!row) break;
    const uint32_t idx = static_cast<uint32_t>(a.Int(0));
    while (t < logs.tasks_size() && logs.tasks(t).task_index() < idx) ++t;
    if (t == logs.tasks_size() || logs.tasks(t).task_index() != idx) continue;
    proto::TaskAttempt* at = logs.mutable_tasks(t)->add_attempts();
    at->set_attempt(static_cast<uint32_t>(a.Int(1)));
    at->set_worker_id(a.Text(2));
    at->set_worker_name(a.Text(3));
    at->set_started_unix_ms(a.Int(4));
    at->set_ended_unix_ms(a.Int(5));
    at->set_outcome(ParseOutcome(a.Text(6)));
    at->set_message(a.Text(7));
  }
  GONIO_RETURN_IF_ERROR(tx->Commit());
  return logs;
}

absl::StatusOr<StoreGauges> JobStore::ReadGauges() {
  std::lock_guard lock(mu_);
  // From the jobs' counters: no task row is read, whatever the size of the jobs.
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("SELECT state, COUNT(*), "
                      "IFNULL(SUM(MAX(0, tasks_total - tasks_done - tasks_leased)), 0), "
                      "IFNULL(SUM(tasks_leased), 0) FROM jobs GROUP BY state"));
  StoreGauges g;
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) break;
    const std::string state = q.Text(0);
    g.jobs_by_state[state] = q.Int(1);
    if (state == "QUEUED" || state == "RUNNING") {
      g.queued_tasks += q.Int(2);
      g.leased_tasks += q.Int(3);
    }
  }
  return g;
}

}  // namespace gonio::server
