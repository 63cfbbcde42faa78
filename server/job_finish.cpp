// The end of a job's life in the store: merging its tasks' results into the BRDF database
// (DATA_DIR/jobs/<id>.db) when the last one lands, and resuming jobs after a restart.
#include <chrono>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "job_store.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {

namespace fs = std::filesystem;

absl::Status JobStore::ResumeUnfinished() {
  std::vector<std::string> to_merge;
  int unfinished = 0;
  {
    std::lock_guard lock(mu_);
    GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT id, state, tasks_done = tasks_total FROM jobs "
                                           "WHERE state IN ('QUEUED', 'RUNNING')"));
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      ++unfinished;
      if (q.Text(1) == "RUNNING" && q.Int(2) != 0) to_merge.push_back(q.Text(0));
    }
  }
  if (unfinished > 0) spdlog::info("job store: resuming {} unfinished job(s)", unfinished);
  // A crash between the last completion and the end of the merge leaves a job like this.
  for (const std::string& id : to_merge) FinalizeJob(id);
  return absl::OkStatus();
}

void JobStore::FinalizeJob(const std::string& job_id) {
  {
    std::lock_guard lock(mu_);
    if (!finalizing_.insert(job_id).second) return;
  }
  const auto merge_start = std::chrono::steady_clock::now();
  absl::Status s = MergeAndWrite(job_id);
  if (options_.metrics != nullptr) {
    options_.metrics->MergeDone(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - merge_start).count(),
        s.ok());
  }
  {
    std::lock_guard lock(mu_);
    if (!s.ok()) {
      // A half-written database is no use and, on a full disk, holds the space the failure's
      // own record needs.
      std::error_code ec;
      fs::remove(fs::path(options_.data_dir) / "jobs" / absl::StrCat(job_id, ".db"), ec);
      const std::string error = absl::StrCat("merge: ", std::string(s.message()));
      if (options_.before_recording_merge_failure) options_.before_recording_merge_failure();
      absl::Status f = [&]() -> absl::Status {
        GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
        GONIO_RETURN_IF_ERROR(FailJobLocked(job_id, error, Now()));
        return tx->Commit();
      }();
      if (!f.ok()) {
        // Issue 13, B3: the job must not stay RUNNING with its watchers waiting forever. Hold
        // the failure in memory (GetJob and Watch report it) and record it at a later sweep;
        // a restart before then merges the job again.
        spdlog::error("job {} FAILED: {}; cannot record it yet ({}), holding it in memory", job_id,
                      error, f.ToString());
        held_failures_[job_id] = error;
      }
    }
    finalizing_.erase(job_id);
  }
  Bump();
}

absl::Status JobStore::MergeAndWrite(const std::string& job_id) {
  storage::BrdfDatabase db;
  std::vector<std::string> blobs;
  {
    std::lock_guard lock(mu_);
    GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT state, material, plan FROM jobs WHERE id = ?"));
    q.Bind(1, job_id);
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row || q.Text(0) != "RUNNING") return absl::OkStatus();  // cancelled meanwhile
    if (!db.material.ParseFromString(q.Blob(1)) || !db.plan.ParseFromString(q.Blob(2))) {
      return absl::DataLossError("stored material or plan unreadable");
    }
    GONIO_ASSIGN_OR_RETURN(
        t, db_->Prepare("SELECT t.idx, t.state, r.result FROM tasks t LEFT JOIN task_results r "
                        "ON r.job_id = t.job_id AND r.idx = t.idx WHERE t.job_id = ? "
                        // A target-error direction's tree is its round-0 task's (job_rounds.cpp).
                        "AND (t.direction IS NULL OR t.idx = t.direction) ORDER BY t.idx"));
    t.Bind(1, job_id);
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(trow, t.Step());
      if (!trow) break;
      if (t.Text(1) != "DONE" || t.IsNull(2)) {
        return absl::InternalError(absl::StrCat("task ", t.Int(0), " is ", t.Text(1),
                                                t.IsNull(2) ? " without a result" : ""));
      }
      blobs.push_back(t.Blob(2));
    }
  }
  // The merge and the write run without the lock: they can take a while on big jobs.
  std::vector<proto::CaptureTree> trees(blobs.size());
  for (size_t i = 0; i < blobs.size(); ++i) {
    if (!trees[i].ParseFromString(blobs[i])) {
      return absl::DataLossError(absl::StrCat("task ", i, ": stored result unreadable"));
    }
  }
  blobs.clear();
  GONIO_ASSIGN_OR_RETURN(sphere, storage::MergeCaptureTrees(db.plan, std::move(trees)));
  db.sphere = std::move(sphere);
  uint64_t records = 0;
  for (const proto::IncidentSample& s : db.sphere.incident()) records += s.records_size();
  const std::string rel = absl::StrCat("jobs/", job_id, ".db");
  const std::string path = (fs::path(options_.data_dir) / rel).string();
  GONIO_RETURN_IF_ERROR(storage::WriteBrdfDatabase(path, db));
  GONIO_ASSIGN_OR_RETURN(sha, storage::FileSha256(path));
  std::error_code ec;
  const uint64_t bytes = fs::file_size(path, ec);
  if (ec) return absl::InternalError(absl::StrCat(path, ": ", ec.message()));

  std::lock_guard lock(mu_);
  GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
  GONIO_ASSIGN_OR_RETURN(
      u,
      db_->Prepare(
          "UPDATE jobs SET state = 'SUCCEEDED', database_path = ?, sha256 = ?, database_bytes = ?, "
          "records = ?, updated_ms = ? WHERE id = ? AND state = 'RUNNING'"));
  u.Bind(1, rel)
      .Bind(2, sha)
      .Bind(3, int64_t(bytes))
      .Bind(4, int64_t(records))
      .Bind(5, Now())
      .Bind(6, job_id);
  GONIO_RETURN_IF_ERROR(u.Run());
  const bool succeeded = db_->Changes() > 0;
  if (succeeded) {
    // Issue 27: every task's tree stayed in jobs.sqlite after the merge (5.15 MB beside 16 MB of
    // databases in one run); the job's database holds them now.
    GONIO_ASSIGN_OR_RETURN(d, db_->Prepare("DELETE FROM task_results WHERE job_id = ?"));
    d.Bind(1, job_id);
    GONIO_RETURN_IF_ERROR(d.Run());
  }
  GONIO_RETURN_IF_ERROR(tx->Commit());
  specs_.erase(job_id);
  // Hand the freed pages back to the file system (the store is auto_vacuum = INCREMENTAL).
  if (absl::Status v = db_->Exec("PRAGMA incremental_vacuum"); !v.ok()) {
    spdlog::warn("job store: incremental vacuum: {}", v.ToString());
  }
  CheckpointLocked(true);
  if (succeeded) {
    spdlog::info("job SUCCEEDED job={} database={} bytes={} records={}", job_id, path, bytes,
                 records);
  } else {
    fs::remove(path, ec);  // cancelled while merging
  }
  return absl::OkStatus();
}

}  // namespace gonio::server
