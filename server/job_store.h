// The coordinator's state: jobs, tasks, workers and leases in SQLite (DATA_DIR/jobs.sqlite, WAL),
// and the merge of a finished job into its BRDF database (DATA_DIR/jobs/<id>.db). Plain C++, no
// gRPC: the services in coordinator.cpp only translate to and from these calls.
//
// Life of a job: Submit makes one QUEUED task per incident direction (proto::IncidentDirections
// of the plan after proto::WithDefaults). The job is QUEUED until its first lease, then RUNNING.
// A lease lasts lease_seconds from the lease or the last heartbeat; each lease counts an attempt.
// An expired lease re-queues its task; a failed task is re-queued too, until a task has used
// max_task_attempts attempts, which fails the job with the task's reason. When the last task is
// DONE the results are merged in task order, written, and the job SUCCEEDED. Late and duplicate
// completions (lease expired, re-leased, job no longer running) are ignored.
//
// Restart: Open on an existing store resumes every unfinished job. LEASED tasks stay leased
// until their (persisted, wall-clock) expiry extended by the coordinator's downtime (from the
// last time it recorded itself alive, every sweep and at shutdown, to Open) and to at least
// max(lease, 10 s) after Open, so a worker that
// outlived the coordinator can still heartbeat and complete however long the outage; a job
// whose tasks were all DONE but whose merge had not finished is merged again during Open.
//
// Integrity at Open: jobs.sqlite passes PRAGMA quick_check or Open is DATA_LOSS naming the file
// and what to do; a missing, empty or job-less store beside job databases in DATA_DIR/jobs is
// FAILED_PRECONDITION (it would orphan them) naming both.
//
// A merge that cannot be written (disk full) fails its job with the reason; when even that
// cannot be recorded, the failure is held in memory (GetJob and Watch report it) and recorded by
// a later sweep.
//
// Priorities (issue 13): a job has a priority in [kMinPriority, kMaxPriority] (default 0, set at
// Submit, changed by SetPriority while it is QUEUED or RUNNING); LeaseTask takes the highest
// priority first, then the older job (FIFO within a priority), then the lowest task index.
//
// The attempt log (issue 13): every lease opens an attempt (task_attempts table: task, attempt
// number, worker id and name, start) that ends exactly once, with its end time, an outcome and a
// message: succeeded (result accepted), failed (Fail, with the worker's reason), expired (lease
// ran out), refused (the result failed the checks; the message says why), cancelled (the job was
// cancelled, or failed through another task, while it ran) or released (handed back on SIGTERM).
// It is SQLite like the rest, so it survives restarts; JobLogs reads it. Attempt starts and ends
// are logged as key=value lines (job=, task=, attempt=, worker=, outcome=).
//
// Thread-safe: one connection behind a mutex; the merge of a finished job runs outside it.
// Group commit (issue 27): registrations, leases, heartbeats, completions and failures are
// transactions (SAVEPOINTs) inside one shared SQLite transaction, committed by a committer thread
// group_commit_ms after the first joined; each of these calls but Heartbeat returns only after
// its batch committed (its error if the commit failed). Every other write commits at once, with
// the open batch before it.
#ifndef GONIO_SERVER_JOB_STORE_H_
#define GONIO_SERVER_JOB_STORE_H_

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/proto/priority.h"
#include "gonio/sampling.pb.h"
#include "gonio/service.pb.h"
#include "metrics.h"

namespace gonio::server {

class Database;
class Transaction;

inline constexpr int kMinPriority = proto::kMinJobPriority;
inline constexpr int kMaxPriority = proto::kMaxJobPriority;

struct JobStoreOptions {
  std::string data_dir;  // created if missing
  double lease_seconds = 30.0;
  int max_task_attempts = 3;
  double idle_retry_seconds = 0.5;  // told to workers when there is no task
  // Wall clock in Unix milliseconds; tests inject a fake one. Default: std::chrono::system_clock.
  std::function<int64_t()> now_ms;
  // Limits on what one Submit or Register may cost (issue 13); each is a coordinator flag.
  proto::PlanLimits plan_limits;
  proto::MaterialLimits material_limits;
  size_t max_material_bytes = 1 << 20;  // the serialized material, stored and sent with leases
  size_t max_plan_bytes = 256 << 10;    // the serialized plan, likewise (issue 27)
  int max_workers = 10000;              // workers seen within the ListWorkers horizon
  // Counters and histograms to feed (server/metrics.h); may be null. Must outlive the store.
  Metrics* metrics = nullptr;
  // Group commit (issue 27): leases, completions, failures and heartbeats join one SQLite
  // transaction that a committer thread commits this long after the first of them joined (or at
  // max_batch of them); a lease, completion or failure is answered only once its batch is
  // committed, so an acknowledged result survives a crash. 0: each commits on its own.
  double group_commit_ms = 4.0;
  int max_batch = 256;
  // Fault injection for tests: called after a merge failed, just before its failure is recorded.
  std::function<void()> before_recording_merge_failure;
};

// What Describe and Download need of a SUCCEEDED job.
struct JobArtifact {
  proto::Material material;
  proto::SamplingPlan plan;
  std::string path;  // absolute path of the BRDF database
  std::string sha256;
  uint64_t bytes = 0;
  uint64_t records = 0;
};

class JobStore {
 public:
  // Opens or creates the store in options.data_dir and resumes unfinished jobs.
  // FAILED_PRECONDITION when another store (another coordinator) has the directory open.
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const JobStoreOptions& options);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Validates (after proto::WithDefaults) and stores the job; returns its id ("j-" + 12 hex).
  // INVALID_ARGUMENT whose message starts with "material." or "plan." and the field's path; also
  // for a material or plan over its byte limit, or carrying a field this build does not know
  // (named by its path and number, proto::RefuseUnknownFields).
  // `owner` is the submitting client's name (empty without tokens), kept for JobOwner.
  // `priority` outside [kMinPriority, kMaxPriority] is INVALID_ARGUMENT naming "priority".
  // `sweep_id` groups a sweep's jobs (up to 64 of [A-Za-z0-9._-]; else INVALID_ARGUMENT).
  absl::StatusOr<std::string> SubmitJob(const proto::Material& material,
                                        const proto::SamplingPlan& plan,
                                        const std::string& owner = "", int priority = 0,
                                        const std::string& sweep_id = "");
  // Changes a QUEUED or RUNNING job's priority; returns its status. NOT_FOUND, INVALID_ARGUMENT
  // ("priority: ..."), FAILED_PRECONDITION for a finished job.
  absl::StatusOr<proto::JobStatus> SetPriority(const std::string& job_id, int priority);
  // The attempt log of a job (every task, in task order, with its attempts in the order they
  // started), or of its task `task` only. NOT_FOUND naming the job id for an unknown job, or the
  // task for an index past the job's tasks. This is the one call the CLI (`gonio logs`, through
  // JobService.GetJobLogs) and any other view of the attempts use.
  absl::StatusOr<proto::JobLogs> JobLogs(const std::string& job_id,
                                         std::optional<uint32_t> task = std::nullopt);
  // Jobs by state, queued tasks (the queue depth) and live leases, for the metrics page.
  absl::StatusOr<StoreGauges> ReadGauges();
  // Who submitted the job ('' for a job submitted without tokens); NOT_FOUND.
  absl::StatusOr<std::string> JobOwner(const std::string& job_id);
  absl::StatusOr<proto::JobStatus> GetJob(const std::string& job_id);  // NOT_FOUND
  // Jobs oldest first (newest first with `newest_first`), each with its owner; with `owners`, only
  // the jobs those names submitted (issue 27: a client lists its own and its groups' jobs). Paged
  // (server/job_listing.cpp): at most `limit` jobs (0: all) after the position `page_token` names
  // (empty: from the oldest); `next_page_token`, when given, is set to the token of the next page,
  // or empty after the last. A token that does not parse is INVALID_ARGUMENT naming page_token.
  absl::StatusOr<std::vector<proto::JobStatus>> ListJobs(
      const std::optional<std::set<std::string>>& owners = std::nullopt,
      const std::string& page_token = "", int limit = 0, std::string* next_page_token = nullptr,
      bool newest_first = false);
  // Removes a SUCCEEDED, FAILED or CANCELLED job: its rows (job, tasks, results, attempts, owner)
  // and its database file. NOT_FOUND; FAILED_PRECONDITION for a job still QUEUED or RUNNING
  // (cancel it first) or being merged.
  absl::Status DeleteJob(const std::string& job_id);
  // Retention: deletes every finished job last updated before `cutoff_unix_ms`; returns how many.
  absl::StatusOr<int> DeleteFinishedBefore(int64_t cutoff_unix_ms);
  // QUEUED/RUNNING -> CANCELLED; cancelling a CANCELLED job is a no-op; a SUCCEEDED or FAILED
  // job is FAILED_PRECONDITION.
  absl::StatusOr<proto::JobStatus> CancelJob(const std::string& job_id);
  // The job's status, material, plan and tasks (server/job_detail.cpp); NOT_FOUND.
  absl::StatusOr<proto::JobDetail> GetJobDetail(const std::string& job_id);
  // FAILED/CANCELLED -> QUEUED (RUNNING when some tasks are DONE): every task not DONE is queued
  // again with no attempts used, its lease dropped (a late completion of it is ignored); DONE
  // results are kept and the error cleared. A FAILED job whose tasks are all DONE and whose merge
  // failed (a full disk) is merged again from its kept results before this returns (issue 27).
  // FAILED_PRECONDITION for a job in another state, or one done and not failed in its merge.
  // NOT_FOUND.
  absl::StatusOr<proto::JobStatus> RetryJob(const std::string& job_id);
  // The database of a SUCCEEDED job; NOT_FOUND, or FAILED_PRECONDITION naming the state.
  absl::StatusOr<JobArtifact> GetArtifact(const std::string& job_id);

  // Returns the new worker's id ("w-" + 12 hex). At max_workers seen lately, the registration
  // seen longest ago that holds no lease is dropped to make room (issue 27; its worker gets
  // NOT_FOUND and registers again); RESOURCE_EXHAUSTED only when every one holds a lease.
  absl::StatusOr<std::string> RegisterWorker(const std::string& name, uint32_t threads);
  // The next task (oldest job first, lowest index first), after re-queueing expired leases; an
  // empty optional when there is none. NOT_FOUND when the worker is not registered.
  absl::StatusOr<std::optional<proto::Task>> LeaseTask(const std::string& worker_id);
  // Extends the lease. false when the lease is gone (expired, re-leased) or its job is no longer
  // running. NOT_FOUND when the worker is not registered.
  absl::StatusOr<bool> Heartbeat(const std::string& worker_id, const std::string& lease_id);
  // Stores the task's result; true when accepted, false for a late or duplicate completion.
  // A result that fails storage::CheckCaptureTree (wrong task, direction or bins, bad keys,
  // implausible values, an unbalanced energy ledger) counts as a failed attempt (false), logged
  // with the worker's name; it never reaches the merge. The
  // completion of a job's last task merges and writes the job's database before returning; a
  // merge or write error fails the job, not the call.
  //
  // A task that is a piece of a target-error round (issue 31 item 2, server/job_rounds.cpp:
  // Task.end_ray > 0) completes with `piece` instead (its tree is ignored); a piece that does not
  // parse, or is for other rays, is refused like a bad tree. When a round's last piece lands, the
  // direction's pieces are joined in ray order (storage::MergeRoundPieces), whatever order they
  // arrived in, and either the next round's pieces are queued (tasks_total grows) or the
  // direction's capture tree is kept as task `direction`'s result, in the same transaction.
  absl::StatusOr<bool> CompleteTask(const std::string& worker_id, const std::string& lease_id,
                                    const proto::CaptureTree& tree,
                                    const proto::RoundPiece* piece = nullptr);
  // Ends the attempt with `reason`: re-queued, or the job FAILED with
  // "task I (theta T, phi P): reason" once the task has used max_task_attempts. A stale lease is
  // ignored.
  // With `released` (a worker leaving on SIGTERM hands the task back) the task is re-queued and
  // the attempt is not counted.
  absl::Status FailTask(const std::string& worker_id, const std::string& lease_id,
                        const std::string& reason, bool released = false);
  // Re-queues expired leases (failing jobs whose tasks ran out of attempts); returns how many.
  absl::StatusOr<int> SweepExpiredLeases();
  absl::StatusOr<std::vector<proto::WorkerInfo>> ListWorkers();
  // Folds the write-ahead log back into the store file and truncates it (also done after each
  // job's merge).
  void Checkpoint();

  // Change notification for Watch: a counter bumped by every mutation.
  uint64_t ChangeCount() const;
  // Waits until ChangeCount() != seen or the timeout passes; returns ChangeCount().
  uint64_t WaitForChange(uint64_t seen, double timeout_seconds) const;

  // Batches (group commit) committed so far; fewer than the calls in them under load.
  uint64_t BatchesCommitted() const;

  double lease_seconds() const { return options_.lease_seconds; }
  double heartbeat_seconds() const { return options_.lease_seconds / 3.0; }
  double idle_retry_seconds() const { return options_.idle_retry_seconds; }

 private:
  JobStore(const JobStoreOptions& options, std::unique_ptr<Database> db);
  absl::Status CreateSchema();
  void CheckpointLocked(bool truncate);  // caller holds mu_
  absl::Status ResumeUnfinished();
  std::string RandomId(const char* prefix, int hex_chars);
  int64_t Now() const { return options_.now_ms(); }
  void Bump();
  absl::Status ExtendLeasesByDowntime();
  void MarkAliveLocked(int64_t now, bool force = false);  // caller holds mu_
  // Group commit. BatchedLocked opens a transaction in the current batch (caller holds mu_);
  // after its Commit, QueueLocked hands its batch to the committer (or, without group commit,
  // commits it now); AwaitBatch (without mu_) waits until the batch is committed and returns
  // how that went.
  absl::StatusOr<std::unique_ptr<Transaction>> BatchedLocked();
  void QueueLocked(uint64_t batch);
  absl::Status AwaitBatch(uint64_t batch);
  void CommitLoop();
  void OnBatchEnd(uint64_t batch, const absl::Status& s);
  void RecordHeldFailuresLocked();  // caller holds mu_

  // Callers hold mu_.
  absl::StatusOr<int> SweepLocked(int64_t now);
  // SweepLocked unless a call swept less than min(100 ms, lease / 4) ago.
  absl::StatusOr<int> MaybeSweepLocked(int64_t now);
  absl::StatusOr<bool> TouchWorkerLocked(const std::string& worker_id, int64_t now);
  absl::StatusOr<proto::JobStatus> StatusLocked(const std::string& job_id, int64_t now);
  // Ends the task's current attempt with `outcome` ("failed", "expired", "refused") and
  // re-queues the task, or fails the job when it has used its attempts.
  absl::Status FailAttemptLocked(const std::string& job_id, int idx, const std::string& reason,
                                 const char* outcome, int64_t now);
  // The attempt log (job_attempts.cpp).
  absl::Status StartAttemptLocked(const std::string& job_id, int idx, const std::string& lease_id,
                                  const std::string& worker_id, int64_t now);
  // Ends the running attempt of `lease_id` (none: nothing to do).
  absl::Status EndAttemptLocked(const std::string& lease_id, const char* outcome,
                                const std::string& message, int64_t now);
  // Ends every running attempt of the job as cancelled.
  absl::Status EndJobAttemptsLocked(const std::string& job_id, const std::string& message,
                                    int64_t now);
  static absl::Status CheckPriority(int priority);
  absl::Status FailJobLocked(const std::string& job_id, const std::string& error, int64_t now);
  // Deletes a finished job's rows; returns the database file to remove (may be empty).
  absl::StatusOr<std::string> DeleteJobLocked(const std::string& job_id);

  // A job's material and plan, parsed once and shared by its leases and completions (a job's
  // material and plan never change).
  struct JobSpec {
    proto::Material material;
    proto::SamplingPlan plan;
  };
  absl::StatusOr<std::shared_ptr<const JobSpec>> SpecLocked(const std::string& job_id);

  // Rounds as tasks (job_rounds.cpp). Why `piece` is no result of the piece task of `direction`
  // for rays [first_ray, end_ray) (empty: it is).
  static std::string CheckPiece(const JobSpec& spec, uint32_t direction, uint64_t first_ray,
                                uint64_t end_ray, const proto::RoundPiece* piece);
  // After a piece of (direction, round) is DONE: when it was the round's last, merge and decide.
  absl::Status RoundPieceDoneLocked(const std::string& job_id, const JobSpec& spec,
                                    uint32_t direction, uint32_t round, int64_t now);

  // Merges and writes a job whose tasks are all DONE; takes mu_ itself, not during the merge.
  void FinalizeJob(const std::string& job_id);
  absl::Status MergeAndWrite(const std::string& job_id);

  JobStoreOptions options_;
  int lock_fd_ = -1;       // flock on DATA_DIR/lock: one coordinator per data directory
  mutable std::mutex mu_;  // guards db_, rng_, finalizing_
  std::unique_ptr<Database> db_;
  std::mt19937_64 rng_;
  std::set<std::string> finalizing_;                             // jobs being merged now
  std::map<std::string, std::shared_ptr<const JobSpec>> specs_;  // guarded by mu_
  // Jobs whose merge failed when the failure could not be written either: job id -> error.
  std::map<std::string, std::string> held_failures_;  // guarded by mu_
  int64_t last_alive_mark_ms_ = 0;                    // guarded by mu_
  int64_t last_inline_sweep_ms_ = 0;                  // guarded by mu_
  int64_t dropped_registrations_ = 0;                 // guarded by mu_
  // When each worker's last_seen_ms was last written (TouchWorkerLocked).
  std::unordered_map<std::string, int64_t> touched_ms_;  // guarded by mu_
  // The committer (group commit): commit_mu_ is taken after mu_, never before.
  std::thread committer_;
  mutable std::mutex commit_mu_;
  std::condition_variable commit_cv_;   // the committer waits for a batch to commit
  std::condition_variable durable_cv_;  // callers wait for their batch's end
  bool batch_queued_ = false;           // guarded by commit_mu_
  bool stop_committer_ = false;         // guarded by commit_mu_
  uint64_t ended_batch_ = 0;            // guarded by commit_mu_: every batch up to it ended
  uint64_t batches_committed_ = 0;      // guarded by commit_mu_
  std::map<uint64_t, absl::Status> failed_batches_;  // guarded by commit_mu_, the last few
  mutable std::mutex change_mu_;
  mutable std::condition_variable change_cv_;
  uint64_t changes_ = 0;  // guarded by change_mu_
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_JOB_STORE_H_
