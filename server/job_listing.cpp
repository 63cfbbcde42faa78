// JobStore::ListJobs, DeleteJob and DeleteFinishedBefore (issue 27): a shared coordinator's list
// of jobs stays answerable (paged, filtered by owner) and bounded (deletion and retention).
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "job_store.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {
namespace {

namespace fs = std::filesystem;

// A page token is the position of the last job of the page before: "CREATED_MS.ROWID", the list's
// own order, so a job submitted or deleted between pages neither repeats nor shifts the rest.
struct Cursor {
  int64_t created_ms = INT64_MIN;
  int64_t rowid = INT64_MIN;
};

absl::StatusOr<Cursor> ParseToken(const std::string& token) {
  Cursor c;
  if (token.empty()) return c;
  const std::vector<std::string> parts = absl::StrSplit(token, '.');
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &c.created_ms) ||
      !absl::SimpleAtoi(parts[1], &c.rowid)) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_token: '", token.substr(0, 64),
                     "' is not a token this coordinator gave (pass next_page_token as is)"));
  }
  return c;
}

bool Finished(const std::string& state) {
  return state == "SUCCEEDED" || state == "FAILED" || state == "CANCELLED";
}

}  // namespace

absl::StatusOr<std::vector<proto::JobStatus>> JobStore::ListJobs(
    const std::optional<std::set<std::string>>& owners, const std::string& page_token, int limit,
    std::string* next_page_token, bool newest_first) {
  GONIO_ASSIGN_OR_RETURN(after, ParseToken(page_token));
  if (newest_first && page_token.empty()) after = Cursor{INT64_MAX, INT64_MAX};
  if (next_page_token != nullptr) next_page_token->clear();
  std::lock_guard lock(mu_);
  const int64_t now = Now();
  struct Row {
    std::string id, owner;
    int64_t created_ms, rowid;
  };
  std::vector<Row> rows;
  bool more = false;
  {
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare(newest_first
                            ? "SELECT j.id, IFNULL(o.owner, ''), j.created_ms, j.rowid FROM jobs j "
                              "LEFT JOIN job_owners o ON o.job_id = j.id "
                              "WHERE j.created_ms < ?1 OR (j.created_ms = ?1 AND j.rowid < ?2) "
                              "ORDER BY j.created_ms DESC, j.rowid DESC"
                            : "SELECT j.id, IFNULL(o.owner, ''), j.created_ms, j.rowid FROM jobs j "
                              "LEFT JOIN job_owners o ON o.job_id = j.id "
                              "WHERE j.created_ms > ?1 OR (j.created_ms = ?1 AND j.rowid > ?2) "
                              "ORDER BY j.created_ms, j.rowid"));
    q.Bind(1, after.created_ms).Bind(2, after.rowid);
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      std::string owner = q.Text(1);
      if (owners && owners->count(owner) == 0) continue;
      if (limit > 0 && int(rows.size()) == limit) {
        more = true;
        break;
      }
      rows.push_back(Row{q.Text(0), std::move(owner), q.Int(2), q.Int(3)});
    }
  }
  std::vector<proto::JobStatus> out;
  out.reserve(rows.size());
  for (Row& r : rows) {
    GONIO_ASSIGN_OR_RETURN(st, StatusLocked(r.id, now));
    st.set_owner(std::move(r.owner));
    out.push_back(std::move(st));
  }
  if (more && next_page_token != nullptr) {
    *next_page_token = absl::StrCat(rows.back().created_ms, ".", rows.back().rowid);
  }
  return out;
}

absl::StatusOr<std::string> JobStore::DeleteJobLocked(const std::string& job_id) {
  GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT state, database_path FROM jobs WHERE id = ?"));
  q.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  const std::string state = q.Text(0);
  const std::string path = q.Text(1);
  const bool held = held_failures_.count(job_id) != 0;
  if (!Finished(state) && !held) {
    return absl::FailedPreconditionError(absl::StrCat(
        "job ", job_id, " is ", state, ": only a finished job can be deleted (cancel it first)"));
  }
  if (finalizing_.count(job_id) != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job_id, " is being merged; try again in a moment"));
  }
  for (const char* table :
       {"task_attempts", "task_results", "round_results", "tasks", "job_owners"}) {
    GONIO_ASSIGN_OR_RETURN(d,
                           db_->Prepare(absl::StrCat("DELETE FROM ", table, " WHERE job_id = ?")));
    d.Bind(1, job_id);
    GONIO_RETURN_IF_ERROR(d.Run());
  }
  specs_.erase(job_id);
  GONIO_ASSIGN_OR_RETURN(d, db_->Prepare("DELETE FROM jobs WHERE id = ?"));
  d.Bind(1, job_id);
  GONIO_RETURN_IF_ERROR(d.Run());
  held_failures_.erase(job_id);
  return path;
}

absl::Status JobStore::DeleteJob(const std::string& job_id) {
  std::string path;
  {
    std::lock_guard lock(mu_);
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(p, DeleteJobLocked(job_id));
    GONIO_RETURN_IF_ERROR(tx->Commit());
    path = std::move(p);
  }
  // After the commit: a crash in between leaves a file no row names, never a row without a file.
  std::error_code ec;
  fs::remove(fs::path(options_.data_dir) / "jobs" / absl::StrCat(job_id, ".db"), ec);
  if (!path.empty()) fs::remove(fs::path(options_.data_dir) / path, ec);
  Bump();
  spdlog::info("job deleted job={}", job_id);
  return absl::OkStatus();
}

absl::StatusOr<int> JobStore::DeleteFinishedBefore(int64_t cutoff_unix_ms) {
  std::vector<std::string> ids;
  {
    std::lock_guard lock(mu_);
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare("SELECT id FROM jobs WHERE state IN ('SUCCEEDED', 'FAILED', 'CANCELLED') "
                        "AND updated_ms < ? ORDER BY updated_ms LIMIT 1000"));
    q.Bind(1, cutoff_unix_ms);
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      ids.push_back(q.Text(0));
    }
  }
  int n = 0;
  for (const std::string& id : ids) {
    absl::Status s = DeleteJob(id);
    if (s.ok()) {
      ++n;
    } else if (!absl::IsNotFound(s)) {
      spdlog::warn("retention: cannot delete job {}: {}", id, s.ToString());
    }
  }
  return n;
}

}  // namespace gonio::server
