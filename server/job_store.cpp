#include "job_store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/proto/unknown_fields.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/rounds.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {
namespace {

namespace fs = std::filesystem;

// The schema. States are stored as their names so the file reads well in the sqlite3 shell.
// jobs.plan is the plan after proto::WithDefaults, so a task's trace never depends on the
// defaults of the binary that runs it.
//
// The per-task cost must not grow with the job (issue 14): the jobs row keeps counters
// (tasks_total, tasks_done, tasks_leased, done_ms_total: the sum of done_ms - leased_ms over DONE
// tasks, for the ETA), so a status, a completion and a lease never aggregate over a job's task
// rows; and the results (serialized proto::CaptureTree) live in task_results, out of the task rows
// that leases, heartbeats and sweeps read and rewrite.
constexpr char kSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  id TEXT PRIMARY KEY,
  state TEXT NOT NULL,
  material BLOB NOT NULL,
  plan BLOB NOT NULL,
  material_name TEXT NOT NULL,
  error TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL,
  database_path TEXT,
  sha256 TEXT,
  database_bytes INTEGER NOT NULL DEFAULT 0,
  records INTEGER NOT NULL DEFAULT 0,
  tasks_total INTEGER NOT NULL DEFAULT 0,
  tasks_done INTEGER NOT NULL DEFAULT 0,
  tasks_leased INTEGER NOT NULL DEFAULT 0,
  done_ms_total INTEGER NOT NULL DEFAULT 0,
  priority INTEGER NOT NULL DEFAULT 0,
  sweep_id TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS tasks (
  job_id TEXT NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL,
  theta_deg REAL NOT NULL,
  phi_deg REAL NOT NULL,
  state TEXT NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0,
  expirations INTEGER NOT NULL DEFAULT 0,
  lease_id TEXT,
  worker_id TEXT,
  lease_expiry_ms INTEGER,
  leased_ms INTEGER,
  done_ms INTEGER,
  last_error TEXT NOT NULL DEFAULT '',
  direction INTEGER,
  round INTEGER NOT NULL DEFAULT 0,
  first_ray INTEGER NOT NULL DEFAULT 0,
  end_ray INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (job_id, idx)
);
CREATE TABLE IF NOT EXISTS task_results (
  job_id TEXT NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL,
  result BLOB NOT NULL,
  PRIMARY KEY (job_id, idx)
);
-- Issue 31 item 2: the pieces of a target-error direction's rounds (server/job_rounds.cpp), each
-- a task row of its own (direction, round, rays [first_ray, end_ray)), whose exits wait here until
-- the direction is done; its capture tree then goes to task_results under idx = direction.
CREATE TABLE IF NOT EXISTS round_results (
  job_id TEXT NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL,
  direction INTEGER NOT NULL,
  round INTEGER NOT NULL,
  first_ray INTEGER NOT NULL,
  result BLOB NOT NULL,
  PRIMARY KEY (job_id, idx)
);
CREATE INDEX IF NOT EXISTS round_results_by_direction ON round_results(job_id, direction, first_ray);
CREATE INDEX IF NOT EXISTS tasks_by_lease ON tasks(lease_id);
CREATE INDEX IF NOT EXISTS tasks_by_state ON tasks(state, lease_expiry_ms);
CREATE INDEX IF NOT EXISTS tasks_queue ON tasks(job_id, state, idx);
CREATE TABLE IF NOT EXISTS meta (
  key TEXT PRIMARY KEY,
  value INTEGER NOT NULL
);
-- The attempt log (issue 13): one row per lease, ended with its outcome (server/job_store.h).
CREATE TABLE IF NOT EXISTS task_attempts (
  job_id TEXT NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  lease_id TEXT NOT NULL,
  worker_id TEXT NOT NULL,
  worker_name TEXT NOT NULL DEFAULT '',
  started_ms INTEGER NOT NULL,
  ended_ms INTEGER,
  outcome TEXT NOT NULL DEFAULT 'running',
  message TEXT NOT NULL DEFAULT ''
);
CREATE INDEX IF NOT EXISTS task_attempts_by_task ON task_attempts(job_id, idx, attempt);
CREATE INDEX IF NOT EXISTS task_attempts_by_lease ON task_attempts(lease_id);
CREATE TABLE IF NOT EXISTS workers (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  threads INTEGER NOT NULL,
  registered_ms INTEGER NOT NULL,
  last_seen_ms INTEGER NOT NULL,
  tasks_completed INTEGER NOT NULL DEFAULT 0
);
)sql";

// Who submitted each job (issue 13): the caller's name from the tokens file, '' without tokens.
// A table of its own, created on every open, so stores of any schema version gain it as is.
constexpr char kOwnersSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS job_owners (
  job_id TEXT PRIMARY KEY REFERENCES jobs(id),
  owner TEXT NOT NULL
);
)sql";

constexpr int kSchemaVersion = 5;

// A store written by schema version 1 (results in tasks.result, no counters) brought to 2.
constexpr char kMigrateFrom1[] = R"sql(
ALTER TABLE jobs ADD COLUMN tasks_total INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN tasks_done INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN tasks_leased INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN done_ms_total INTEGER NOT NULL DEFAULT 0;
UPDATE jobs SET
  tasks_total = (SELECT COUNT(*) FROM tasks t WHERE t.job_id = jobs.id),
  tasks_done = (SELECT COUNT(*) FROM tasks t WHERE t.job_id = jobs.id AND t.state = 'DONE'),
  tasks_leased = (SELECT COUNT(*) FROM tasks t WHERE t.job_id = jobs.id AND t.state = 'LEASED'),
  done_ms_total = (SELECT IFNULL(SUM(done_ms - leased_ms), 0) FROM tasks t
                   WHERE t.job_id = jobs.id AND t.state = 'DONE');
INSERT OR REPLACE INTO task_results (job_id, idx, result)
  SELECT job_id, idx, result FROM tasks WHERE state = 'DONE' AND result IS NOT NULL;
UPDATE tasks SET result = NULL;
)sql";

// Schema 2 brought to 3 (issue 13): job priorities, and the attempt log (its table comes with
// kSchema) seeded with the attempts running now, so their ends are logged too.
constexpr char kMigrateFrom2[] = R"sql(
ALTER TABLE jobs ADD COLUMN priority INTEGER NOT NULL DEFAULT 0;
INSERT INTO task_attempts (job_id, idx, attempt, lease_id, worker_id, worker_name, started_ms)
  SELECT t.job_id, t.idx, MAX(t.attempts, 1), t.lease_id, IFNULL(t.worker_id, ''),
         IFNULL(w.name, ''), IFNULL(t.leased_ms, 0)
  FROM tasks t LEFT JOIN workers w ON w.id = t.worker_id
  WHERE t.state = 'LEASED' AND t.lease_id IS NOT NULL;
)sql";

// Schema 3 brought to 4 (issue 29): the sweep a job belongs to.
constexpr char kMigrateFrom3[] = R"sql(
ALTER TABLE jobs ADD COLUMN sweep_id TEXT NOT NULL DEFAULT '';
)sql";

// Schema 4 brought to 5 (issue 31 item 2): tasks that are pieces of a target-error round.
constexpr char kMigrateFrom4[] = R"sql(
ALTER TABLE tasks ADD COLUMN direction INTEGER;
ALTER TABLE tasks ADD COLUMN round INTEGER NOT NULL DEFAULT 0;
ALTER TABLE tasks ADD COLUMN first_ray INTEGER NOT NULL DEFAULT 0;
ALTER TABLE tasks ADD COLUMN end_ray INTEGER NOT NULL DEFAULT 0;
)sql";

// After any migration: the lease order (highest priority, then oldest job).
constexpr char kIndexes[] = R"sql(
CREATE INDEX IF NOT EXISTS jobs_lease_order ON jobs(priority DESC, created_ms);
-- Issue 27: the lease query walked every job in lease order, finished ones too (14-23 ms per lease
-- with 100,000 finished jobs in history); this index holds the unfinished ones only.
CREATE INDEX IF NOT EXISTS jobs_active_lease_order ON jobs(priority DESC, created_ms)
  WHERE state IN ('QUEUED', 'RUNNING');
-- Registering counted the whole workers table; freeing a registration looked up leases by worker.
CREATE INDEX IF NOT EXISTS workers_by_last_seen ON workers(last_seen_ms);
CREATE INDEX IF NOT EXISTS tasks_leased_by_worker ON tasks(worker_id) WHERE state = 'LEASED';
)sql";

constexpr size_t kMaxWorkerName = 256;
constexpr int64_t kRestartGraceMs = 10'000;
constexpr size_t kMaxReason = 4096;

int64_t SystemNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string StateName(proto::JobState s) { return proto::JobState_Name(s); }
proto::JobState ParseState(const std::string& name) {
  proto::JobState s = proto::JOB_STATE_UNSPECIFIED;
  proto::JobState_Parse(name, &s);
  return s;
}
bool IsFinal(proto::JobState s) {
  return s == proto::SUCCEEDED || s == proto::FAILED || s == proto::CANCELLED;
}

// Job databases in DATA_DIR/jobs: what a lost store would orphan.
int CountJobDatabases(const fs::path& dir) {
  int n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".db") ++n;
  }
  return n;
}

absl::Status OrphanedJobs(const std::string& store, const std::string& what, int databases,
                          const std::string& jobs_dir) {
  return absl::FailedPreconditionError(
      absl::StrCat(store, " is ", what, " but ", jobs_dir, " holds ", databases,
                   " job database(s): starting would orphan them. Restore ", store,
                   " from a backup, or move ", jobs_dir, " aside to start with an empty store"));
}

}  // namespace

JobStore::JobStore(const JobStoreOptions& options, std::unique_ptr<Database> db)
    : options_(options), db_(std::move(db)), rng_(std::random_device{}()) {
  if (!options_.now_ms) options_.now_ms = SystemNowMs;
}

JobStore::~JobStore() {
  if (committer_.joinable()) {
    {
      std::lock_guard lock(commit_mu_);
      stop_committer_ = true;
    }
    commit_cv_.notify_all();
    committer_.join();
  }
  if (db_ != nullptr) {
    std::lock_guard lock(mu_);
    db_->FlushBatch().IgnoreError();
  }
  db_.reset();
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

absl::StatusOr<std::unique_ptr<JobStore>> JobStore::Open(const JobStoreOptions& options_in) {
  JobStoreOptions options = options_in;
  if (options.data_dir.empty()) return absl::InvalidArgumentError("data_dir: must be set");
  if (!(options.lease_seconds > 0)) {
    return absl::InvalidArgumentError("lease_seconds: must be positive");
  }
  if (options.max_task_attempts < 1) {
    return absl::InvalidArgumentError("max_task_attempts: must be at least 1");
  }
  std::error_code ec;
  fs::create_directories(fs::path(options.data_dir) / "jobs", ec);
  if (ec) {
    return absl::UnavailableError(
        absl::StrCat(options.data_dir, ": cannot create data directory: ", ec.message()));
  }
  options.data_dir = fs::absolute(options.data_dir).lexically_normal().string();
  // Two coordinators on one store would hand out the same tasks twice.
  const std::string lock_path = (fs::path(options.data_dir) / "lock").string();
  const int lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd < 0) {
    return absl::UnavailableError(absl::StrCat(lock_path, ": ", std::strerror(errno)));
  }
  if (::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd);
    return absl::FailedPreconditionError(
        absl::StrCat(options.data_dir, ": in use by another coordinator"));
  }
  // Integrity (issue 13, B7): a jobs.sqlite lost or truncated to nothing would otherwise start
  // as an empty store and orphan every job; a damaged page would surface only at some later call.
  const std::string store_path = (fs::path(options.data_dir) / "jobs.sqlite").string();
  const std::string jobs_dir = (fs::path(options.data_dir) / "jobs").string();
  const int databases = CountJobDatabases(jobs_dir);
  if (databases > 0) {
    std::error_code size_ec;
    const bool exists = fs::exists(store_path, size_ec);
    if (!exists || fs::file_size(store_path, size_ec) == 0) {
      ::close(lock_fd);
      return OrphanedJobs(store_path, exists ? "empty (0 bytes)" : "missing", databases, jobs_dir);
    }
  }
  // Issue 27: an emptied store is refused whatever else is present: truncated to 0 bytes with
  // only unfinished jobs (no databases yet) it used to start empty, silently losing them. A store
  // that is missing altogether starts afresh, unless its write-ahead log is still there.
  {
    std::error_code size_ec;
    const bool exists = fs::exists(store_path, size_ec);
    const bool empty = exists && fs::file_size(store_path, size_ec) == 0 && !size_ec;
    const bool wal = fs::exists(store_path + "-wal", size_ec);
    if (empty || (!exists && wal)) {
      ::close(lock_fd);
      return absl::FailedPreconditionError(absl::StrCat(
          store_path, " is ", empty ? "empty (0 bytes)" : "missing beside its write-ahead log",
          ": its jobs are lost, and starting would hide that. Restore it from a backup, or remove ",
          store_path, empty ? "" : " and its -wal and -shm files",
          " to start deliberately with an empty store"));
    }
  }
  auto db = Database::Open(store_path);
  if (!db.ok()) {
    ::close(lock_fd);
    return db.status();
  }
  std::unique_ptr<JobStore> store(new JobStore(options, std::move(*db)));
  store->lock_fd_ = lock_fd;
  {
    GONIO_ASSIGN_OR_RETURN(q, store->db_->Prepare("PRAGMA quick_check"));
    absl::StatusOr<bool> row = q.Step();
    const std::string verdict =
        !row.ok() ? std::string(row.status().message()) : (*row ? q.Text(0) : "no answer");
    if (verdict != "ok") {
      return absl::DataLossError(absl::StrCat(
          store_path, " is damaged (PRAGMA quick_check: ", verdict,
          "). Stop here: restore it from a backup, or salvage it with `sqlite3 ", store_path,
          " .recover | sqlite3 recovered.sqlite` and put the result in its place"));
    }
  }
  // Issue 27: pages freed when a job's trees are deleted after its merge go back to the file
  // system (PRAGMA incremental_vacuum), so jobs.sqlite stays small. A new store takes the mode at
  // once; one written before needs a VACUUM, once.
  {
    GONIO_RETURN_IF_ERROR(store->db_->Exec("PRAGMA auto_vacuum = INCREMENTAL"));
    int64_t mode = 0;
    {
      GONIO_ASSIGN_OR_RETURN(q, store->db_->Prepare("PRAGMA auto_vacuum"));
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      mode = row ? q.Int(0) : 0;
    }
    if (mode != 2) {
      spdlog::info("job store: converting {} to incremental auto-vacuum (once)", store_path);
      GONIO_RETURN_IF_ERROR(store->db_->Exec("VACUUM"));
    }
  }
  GONIO_RETURN_IF_ERROR(store->CreateSchema());
  if (databases > 0) {
    GONIO_ASSIGN_OR_RETURN(q, store->db_->Prepare("SELECT COUNT(*) FROM jobs"));
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (row && q.Int(0) == 0) {
      return OrphanedJobs(store_path, "a store without jobs", databases, jobs_dir);
    }
  }
  GONIO_RETURN_IF_ERROR(store->ExtendLeasesByDowntime());
  GONIO_RETURN_IF_ERROR(store->ResumeUnfinished());
  JobStore* raw = store.get();
  store->db_->set_on_batch_end(
      [raw](uint64_t batch, const absl::Status& s) { raw->OnBatchEnd(batch, s); });
  if (store->options_.group_commit_ms > 0) {
    store->committer_ = std::thread([raw] { raw->CommitLoop(); });
  }
  return store;
}

absl::StatusOr<std::unique_ptr<Transaction>> JobStore::BatchedLocked() {
  return Transaction::BeginBatched(db_.get(), std::max(1, options_.max_batch));
}

void JobStore::QueueLocked(uint64_t batch) {
  if (batch == 0) return;
  if (!committer_.joinable()) {
    db_->FlushBatch().IgnoreError();  // AwaitBatch reports how it went
    return;
  }
  {
    std::lock_guard lock(commit_mu_);
    batch_queued_ = true;
  }
  commit_cv_.notify_one();
}

absl::Status JobStore::AwaitBatch(uint64_t batch) {
  if (batch == 0) return absl::OkStatus();
  std::unique_lock lock(commit_mu_);
  durable_cv_.wait(lock, [&] { return ended_batch_ >= batch; });
  if (auto it = failed_batches_.find(batch); it != failed_batches_.end()) return it->second;
  return absl::OkStatus();
}

void JobStore::OnBatchEnd(uint64_t batch, const absl::Status& s) {
  {
    std::lock_guard lock(commit_mu_);
    ended_batch_ = std::max(ended_batch_, batch);
    if (s.ok()) ++batches_committed_;
    if (!s.ok()) {
      spdlog::error("job store: batch {} did not commit: {}", batch, s.ToString());
      failed_batches_[batch] = s;
      // Waiters read their batch's entry as soon as it ends; keep the last few only.
      while (failed_batches_.size() > 1024) failed_batches_.erase(failed_batches_.begin());
    }
  }
  durable_cv_.notify_all();
}

uint64_t JobStore::BatchesCommitted() const {
  std::lock_guard lock(commit_mu_);
  return batches_committed_;
}

void JobStore::CommitLoop() {
  const auto delay = std::chrono::duration<double, std::milli>(options_.group_commit_ms);
  std::unique_lock lock(commit_mu_);
  for (;;) {
    commit_cv_.wait(lock, [&] { return batch_queued_ || stop_committer_; });
    if (!batch_queued_) break;  // stopping, nothing left
    batch_queued_ = false;
    const bool stopping = stop_committer_;
    lock.unlock();
    // The bounded delay: calls arriving meanwhile join the batch and share its commit.
    if (!stopping) std::this_thread::sleep_for(delay);
    {
      std::lock_guard db_lock(mu_);
      db_->FlushBatch().IgnoreError();  // OnBatchEnd tells the waiters
    }
    lock.lock();
  }
}

absl::Status JobStore::ExtendLeasesByDowntime() {
  std::lock_guard lock(mu_);
  const int64_t now = Now();
  // The last moment this store was known alive: its own stamp (every sweep, at shutdown), or a
  // worker's last call, whichever is later.
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("SELECT MAX(IFNULL((SELECT value FROM meta WHERE key = 'alive_ms'), 0), "
                      "IFNULL((SELECT MAX(last_seen_ms) FROM workers), 0))"));
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  const int64_t last_alive = row ? q.Int(0) : 0;
  const int64_t downtime = last_alive > 0 ? now - last_alive : 0;
  if (downtime <= 0) return absl::OkStatus();
  // Issue 13, B5: a lease that ran out while nobody could heartbeat it is not the worker's
  // fault; its finished result must still count. Every live lease gets the downtime back.
  GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
  // And at least one lease (10 s at the least) from now: a worker's channel reconnects with
  // backoff, so its first heartbeat after the restart can take a few seconds.
  const int64_t grace_ms =
      std::max<int64_t>(kRestartGraceMs, std::llround(options_.lease_seconds * 1000));
  GONIO_ASSIGN_OR_RETURN(
      u, db_->Prepare("UPDATE tasks SET lease_expiry_ms = MAX(lease_expiry_ms + ?, ?) WHERE state "
                      "= 'LEASED' AND job_id IN (SELECT id FROM jobs WHERE state = 'RUNNING')"));
  u.Bind(1, downtime).Bind(2, now + grace_ms);
  GONIO_RETURN_IF_ERROR(u.Run());
  const int64_t extended = db_->Changes();
  MarkAliveLocked(now, /*force=*/true);
  GONIO_RETURN_IF_ERROR(tx->Commit());
  if (extended > 0) {
    spdlog::info("job store: down for {:.1f} s; extended {} live lease(s) by that", downtime / 1e3,
                 extended);
  }
  return absl::OkStatus();
}

void JobStore::MarkAliveLocked(int64_t now, bool force) {
  // A stamp a second is enough to measure a downtime; don't write one per lease.
  if (!force && now - last_alive_mark_ms_ < 1000) return;
  last_alive_mark_ms_ = now;
  absl::StatusOr<Statement> q =
      db_->Prepare("INSERT OR REPLACE INTO meta (key, value) VALUES ('alive_ms', ?)");
  absl::Status s = q.ok() ? q->Bind(1, now).Run() : q.status();
  if (!s.ok()) spdlog::warn("job store: cannot record being alive: {}", s.ToString());
}

void JobStore::RecordHeldFailuresLocked() {
  for (auto it = held_failures_.begin(); it != held_failures_.end();) {
    absl::Status s = [&]() -> absl::Status {
      GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
      GONIO_RETURN_IF_ERROR(FailJobLocked(it->first, it->second, Now()));
      return tx->Commit();
    }();
    if (!s.ok()) return;  // still cannot write; try again next sweep
    spdlog::info("job {}: merge failure recorded", it->first);
    it = held_failures_.erase(it);
  }
}

absl::Status JobStore::CreateSchema() {
  int64_t version = 0;
  {
    GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("PRAGMA user_version"));
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (row) version = q.Int(0);
  }
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat(options_.data_dir, ": job store has schema version ", version,
                     ", this coordinator knows up to ", kSchemaVersion));
  }
  GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
  GONIO_RETURN_IF_ERROR(db_->Exec(kSchema));
  GONIO_RETURN_IF_ERROR(db_->Exec(kOwnersSchema));
  if (version == 1) GONIO_RETURN_IF_ERROR(db_->Exec(kMigrateFrom1));
  if (version == 1 || version == 2) GONIO_RETURN_IF_ERROR(db_->Exec(kMigrateFrom2));
  if (version >= 1 && version <= 3) GONIO_RETURN_IF_ERROR(db_->Exec(kMigrateFrom3));
  if (version >= 1 && version <= 4) {
    GONIO_RETURN_IF_ERROR(db_->Exec(kMigrateFrom4));
    spdlog::info("job store: migrated schema {} to {}", version, kSchemaVersion);
  }
  GONIO_RETURN_IF_ERROR(db_->Exec(kIndexes));
  GONIO_RETURN_IF_ERROR(db_->Exec(absl::StrCat("PRAGMA user_version = ", kSchemaVersion)));
  return tx->Commit();
}

void JobStore::CheckpointLocked(bool truncate) {
  // A checkpoint cannot run inside the open batch.
  db_->FlushBatch().IgnoreError();
  // WAL frames pile up between checkpoints and every read looks pages up in them; SQLite's
  // automatic checkpoint is PASSIVE and can leave the file long. TRUNCATE after a job ends.
  absl::Status s =
      db_->Exec(truncate ? "PRAGMA wal_checkpoint(TRUNCATE)" : "PRAGMA wal_checkpoint(PASSIVE)");
  if (!s.ok()) spdlog::warn("job store: checkpoint: {}", s.ToString());
}

void JobStore::Checkpoint() {
  std::lock_guard lock(mu_);
  MarkAliveLocked(Now(), /*force=*/true);
  CheckpointLocked(true);
}

std::string JobStore::RandomId(const char* prefix, int hex_chars) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = prefix;
  std::uniform_int_distribution<int> digit(0, 15);
  for (int i = 0; i < hex_chars; ++i) out += kHex[digit(rng_)];
  return out;
}

void JobStore::Bump() {
  {
    std::lock_guard lock(change_mu_);
    ++changes_;
  }
  change_cv_.notify_all();
}

uint64_t JobStore::ChangeCount() const {
  std::lock_guard lock(change_mu_);
  return changes_;
}

uint64_t JobStore::WaitForChange(uint64_t seen, double timeout_seconds) const {
  std::unique_lock lock(change_mu_);
  change_cv_.wait_for(lock, std::chrono::duration<double>(timeout_seconds),
                      [&] { return changes_ != seen; });
  return changes_;
}

absl::StatusOr<std::string> JobStore::SubmitJob(const proto::Material& material,
                                                const proto::SamplingPlan& plan_in,
                                                const std::string& owner, int priority,
                                                const std::string& sweep_id) {
  GONIO_RETURN_IF_ERROR(CheckPriority(priority));
  if (sweep_id.size() > 64 || !std::all_of(sweep_id.begin(), sweep_id.end(), [](char c) {
        return absl::ascii_isalnum(c) || c == '.' || c == '_' || c == '-';
      })) {
    return absl::InvalidArgumentError(
        "sweep_id: at most 64 characters of A-Z, a-z, 0-9, '.', '_' and '-'");
  }
  // The material is stored with the job and sent with every lease: bound it first.
  if (const size_t bytes = material.ByteSizeLong(); bytes > options_.max_material_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("material: ", bytes, " bytes, at most ",
                                                   options_.max_material_bytes,
                                                   " (the coordinator's --max-material-bytes)"));
  }
  // So is the plan (issue 27: a 52 MB plan padded with an unknown field was stored and sent with
  // every lease); neither may carry fields this build does not know, which protobuf would keep.
  GONIO_RETURN_IF_ERROR(proto::RefuseUnknownFields(material, "material"));
  GONIO_RETURN_IF_ERROR(proto::RefuseUnknownFields(plan_in, "plan"));
  if (const size_t bytes = plan_in.ByteSizeLong(); bytes > options_.max_plan_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("plan: ", bytes, " bytes, at most ",
                                                   options_.max_plan_bytes,
                                                   " (the coordinator's --max-plan-bytes)"));
  }
  if (absl::Status s = proto::ValidateMaterial(material, options_.material_limits); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("material.", std::string(s.message())));
  }
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  GONIO_RETURN_IF_ERROR(proto::ValidatePlan(plan, options_.plan_limits));
  if (absl::Status s = proto::ValidateMaterialOver(material, plan.min_nm(), plan.max_nm());
      !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("material.", std::string(s.message())));
  }
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);

  std::string id;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    id = RandomId("j-", 12);
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(
        job,
        db_->Prepare(
            "INSERT INTO jobs (id, state, material, plan, material_name, created_ms, updated_ms, "
            "tasks_total, priority, sweep_id) VALUES (?, 'QUEUED', ?, ?, ?, ?, ?, ?, ?, ?)"));
    job.Bind(1, id)
        .BindBlob(2, material.SerializeAsString())
        .BindBlob(3, plan.SerializeAsString())
        .Bind(4, material.name())
        .Bind(5, now)
        .Bind(6, now)
        .Bind(7, int64_t(dirs.size()))
        .Bind(8, int64_t(priority))
        .Bind(9, sweep_id);
    GONIO_RETURN_IF_ERROR(job.Run());
    // With rounds as tasks (issue 31 item 2), task i is round 0 of direction i (job_rounds.cpp).
    const bool rounds = storage::RoundsAsTasks(plan);
    const storage::RayRange first{0, proto::TargetErrorRays(plan, 0)};
    GONIO_ASSIGN_OR_RETURN(
        task, db_->Prepare("INSERT INTO tasks (job_id, idx, theta_deg, phi_deg, state, direction, "
                           "round, first_ray, end_ray) VALUES (?, ?, ?, ?, 'QUEUED', ?, 0, ?, ?)"));
    for (size_t i = 0; i < dirs.size(); ++i) {
      task.Reset();
      task.Bind(1, id).Bind(2, int64_t(i)).Bind(3, dirs[i].theta_deg()).Bind(4, dirs[i].phi_deg());
      if (rounds) {
        task.Bind(5, int64_t(i)).Bind(6, int64_t(first.first_ray)).Bind(7, int64_t(first.end_ray));
      } else {
        task.BindNull(5).Bind(6, int64_t(0)).Bind(7, int64_t(0));
      }
      GONIO_RETURN_IF_ERROR(task.Run());
    }
    GONIO_ASSIGN_OR_RETURN(own,
                           db_->Prepare("INSERT INTO job_owners (job_id, owner) VALUES (?, ?)"));
    own.Bind(1, id).Bind(2, owner);
    GONIO_RETURN_IF_ERROR(own.Run());
    GONIO_RETURN_IF_ERROR(tx->Commit());
  }
  Bump();
  if (options_.metrics != nullptr) options_.metrics->JobSubmitted();
  spdlog::info("job submitted job={} material='{}' tasks={} rays={} priority={} owner='{}'", id,
               material.name(), dirs.size(), plan.rays(), priority, owner);
  return id;
}

absl::StatusOr<proto::JobStatus> JobStore::StatusLocked(const std::string& job_id, int64_t now) {
  (void)now;
  proto::JobStatus st;
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("SELECT state, material_name, error, created_ms, updated_ms, database_bytes, "
                      "tasks_total, tasks_done, tasks_leased, done_ms_total, priority, sweep_id "
                      "FROM jobs WHERE id = ?"));
  q.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  st.set_job_id(job_id);
  st.set_state(ParseState(q.Text(0)));
  st.set_material_name(q.Text(1));
  st.set_error(q.Text(2));
  if (auto held = held_failures_.find(job_id);
      held != held_failures_.end() && st.state() == proto::RUNNING) {
    st.set_state(proto::FAILED);
    st.set_error(held->second);
  }
  st.set_created_unix_ms(q.Int(3));
  st.set_updated_unix_ms(q.Int(4));
  st.set_database_bytes(static_cast<uint64_t>(q.Int(5)));
  st.set_priority(static_cast<int32_t>(q.Int(10)));
  st.set_sweep_id(q.Text(11));
  const int64_t total = q.Int(6), done = q.Int(7);
  const int64_t running = IsFinal(st.state()) ? 0 : q.Int(8);
  st.set_tasks_total(static_cast<uint32_t>(total));
  st.set_tasks_done(static_cast<uint32_t>(done));
  st.set_tasks_running(static_cast<uint32_t>(running));
  if (st.state() == proto::SUCCEEDED) {
    st.set_eta_seconds(0);
  } else if (IsFinal(st.state()) || done == 0) {
    st.set_eta_seconds(-1);
  } else {
    // Tasks in flight run in parallel, so the remaining ones drain `running` at a time.
    const double mean_s = double(q.Int(9)) / double(done) / 1000.0;
    st.set_eta_seconds(mean_s * double(total - done) / double(std::max<int64_t>(1, running)));
  }
  return st;
}

absl::StatusOr<proto::JobStatus> JobStore::GetJob(const std::string& job_id) {
  std::lock_guard lock(mu_);
  return StatusLocked(job_id, Now());
}

absl::StatusOr<std::string> JobStore::JobOwner(const std::string& job_id) {
  std::lock_guard lock(mu_);
  GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT IFNULL(o.owner, '') FROM jobs j LEFT JOIN "
                                         "job_owners o ON o.job_id = j.id WHERE j.id = ?"));
  q.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  return q.Text(0);
}

absl::StatusOr<proto::JobStatus> JobStore::CancelJob(const std::string& job_id) {
  absl::StatusOr<proto::JobStatus> out;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(st, StatusLocked(job_id, now));
    if (st.state() == proto::CANCELLED) return st;
    if (IsFinal(st.state())) {
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " already ", StateName(st.state())));
    }
    GONIO_ASSIGN_OR_RETURN(
        u, db_->Prepare("UPDATE jobs SET state = 'CANCELLED', updated_ms = ? WHERE id = ?"));
    u.Bind(1, now).Bind(2, job_id);
    GONIO_RETURN_IF_ERROR(u.Run());
    GONIO_RETURN_IF_ERROR(EndJobAttemptsLocked(job_id, "job cancelled", now));
    out = StatusLocked(job_id, now);
    GONIO_RETURN_IF_ERROR(tx->Commit());
  }
  Bump();
  spdlog::info("job cancelled job={}", job_id);
  return out;
}

absl::StatusOr<JobArtifact> JobStore::GetArtifact(const std::string& job_id) {
  std::lock_guard lock(mu_);
  GONIO_ASSIGN_OR_RETURN(
      q,
      db_->Prepare("SELECT state, material, plan, database_path, sha256, database_bytes, records "
                   "FROM jobs WHERE id = ?"));
  q.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  const proto::JobState state = ParseState(q.Text(0));
  if (state != proto::SUCCEEDED) {
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job_id, " is ", StateName(state), ", not SUCCEEDED"));
  }
  JobArtifact a;
  if (!a.material.ParseFromString(q.Blob(1)) || !a.plan.ParseFromString(q.Blob(2))) {
    return absl::DataLossError(
        absl::StrCat("job ", job_id, ": stored material or plan unreadable"));
  }
  a.path = (fs::path(options_.data_dir) / q.Text(3)).string();
  a.sha256 = q.Text(4);
  a.bytes = static_cast<uint64_t>(q.Int(5));
  a.records = static_cast<uint64_t>(q.Int(6));
  return a;
}

absl::StatusOr<std::string> JobStore::RegisterWorker(const std::string& name, uint32_t threads) {
  std::string id;
  uint64_t batch = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    // A thousand workers starting at once share commits too.
    GONIO_ASSIGN_OR_RETURN(tx, BatchedLocked());
    const int64_t horizon_ms =
        std::max<int64_t>(60'000, std::llround(options_.lease_seconds * 2000));
    GONIO_ASSIGN_OR_RETURN(c, db_->Prepare("SELECT COUNT(*) FROM workers WHERE last_seen_ms >= ?"));
    c.Bind(1, now - horizon_ms);
    GONIO_ASSIGN_OR_RETURN(crow, c.Step());
    if (crow && c.Int(0) >= options_.max_workers) {
      // Issue 27: 10,000 Registers with the shared worker token locked real workers out for the
      // whole horizon. The registration seen longest ago that holds no lease makes room (a live
      // worker is seen at every lease poll; one dropped this way re-registers on NOT_FOUND).
      GONIO_ASSIGN_OR_RETURN(
          stale, db_->Prepare("SELECT w.id FROM workers w WHERE NOT EXISTS (SELECT 1 FROM tasks t "
                              "WHERE t.worker_id = w.id AND t.state = 'LEASED') "
                              "ORDER BY w.last_seen_ms, w.registered_ms LIMIT 1"));
      GONIO_ASSIGN_OR_RETURN(srow, stale.Step());
      if (!srow) {
        return absl::ResourceExhaustedError(absl::StrCat(
            "at most ", options_.max_workers, " registered workers (the coordinator's ",
            "--max-workers); ", c.Int(0), " have been seen in the last ", horizon_ms / 1000,
            " s, every one holding a lease"));
      }
      const std::string dropped = stale.Text(0);
      GONIO_ASSIGN_OR_RETURN(d, db_->Prepare("DELETE FROM workers WHERE id = ?"));
      d.Bind(1, dropped);
      GONIO_RETURN_IF_ERROR(d.Run());
      touched_ms_.erase(dropped);
      ++dropped_registrations_;
      if (dropped_registrations_ % 1000 == 1) {
        spdlog::warn(
            "worker registry full (--max-workers {}): dropped idle registration {} to "
            "make room ({} so far)",
            options_.max_workers, dropped, dropped_registrations_);
      }
    }
    id = RandomId("w-", 12);
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare("INSERT INTO workers (id, name, threads, registered_ms, last_seen_ms) "
                        "VALUES (?, ?, ?, ?, ?)"));
    q.Bind(1, id)
        .Bind(2, name.substr(0, kMaxWorkerName))
        .Bind(3, int64_t(threads))
        .Bind(4, now)
        .Bind(5, now);
    GONIO_RETURN_IF_ERROR(q.Run());
    GONIO_RETURN_IF_ERROR(tx->Commit());
    batch = tx->batch();
    QueueLocked(batch);
  }
  GONIO_RETURN_IF_ERROR(AwaitBatch(batch));
  Bump();
  spdlog::info("worker {} registered: '{}', {} thread(s)", id, name, threads);
  return id;
}

absl::StatusOr<bool> JobStore::TouchWorkerLocked(const std::string& worker_id, int64_t now) {
  // Issue 27: every call rewrote the worker's row and its last_seen_ms index entry; a second's
  // staleness is nothing to ListWorkers' horizon (a minute at least) or to the downtime measured
  // at restart, so a worker seen less than a second ago is not written again.
  constexpr int64_t kTouchEveryMs = 1000;
  if (auto it = touched_ms_.find(worker_id);
      it != touched_ms_.end() && now >= it->second && now - it->second < kTouchEveryMs) {
    return true;
  }
  GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("UPDATE workers SET last_seen_ms = ? WHERE id = ?"));
  q.Bind(1, now).Bind(2, worker_id);
  GONIO_RETURN_IF_ERROR(q.Run());
  if (db_->Changes() == 0) {
    touched_ms_.erase(worker_id);
    return absl::NotFoundError(absl::StrCat("worker_id: worker ", worker_id, " is not registered"));
  }
  if (touched_ms_.size() >= size_t(2 * std::max(1, options_.max_workers))) touched_ms_.clear();
  touched_ms_[worker_id] = now;
  return true;
}

absl::Status JobStore::FailJobLocked(const std::string& job_id, const std::string& error,
                                     int64_t now) {
  GONIO_ASSIGN_OR_RETURN(q,
                         db_->Prepare("UPDATE jobs SET state = 'FAILED', error = ?, updated_ms = ? "
                                      "WHERE id = ? AND state IN ('QUEUED', 'RUNNING')"));
  q.Bind(1, error).Bind(2, now).Bind(3, job_id);
  GONIO_RETURN_IF_ERROR(q.Run());
  if (db_->Changes() == 0) return absl::OkStatus();
  spdlog::warn("job FAILED job={} error=\"{}\"", job_id, error);
  return EndJobAttemptsLocked(job_id, "job failed: " + error, now);
}

absl::Status JobStore::FailAttemptLocked(const std::string& job_id, int idx,
                                         const std::string& reason, const char* outcome,
                                         int64_t now) {
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("SELECT attempts, theta_deg, phi_deg, IFNULL(lease_id, '') FROM tasks "
                      "WHERE job_id = ? AND idx = ?"));
  q.Bind(1, job_id).Bind(2, int64_t(idx));
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::InternalError(absl::StrCat("task ", idx, " of ", job_id, " vanished"));
  const int64_t attempts = q.Int(0);
  GONIO_RETURN_IF_ERROR(EndAttemptLocked(q.Text(3), outcome, reason, now));
  const bool give_up = attempts >= options_.max_task_attempts;
  GONIO_ASSIGN_OR_RETURN(
      u, db_->Prepare(
             "UPDATE tasks SET state = ?, last_error = ?, lease_id = NULL, lease_expiry_ms = NULL "
             "WHERE job_id = ? AND idx = ?"));
  u.Bind(1, give_up ? "FAILED" : "QUEUED").Bind(2, reason).Bind(3, job_id).Bind(4, int64_t(idx));
  GONIO_RETURN_IF_ERROR(u.Run());
  // Every caller ends a LEASED attempt.
  GONIO_ASSIGN_OR_RETURN(
      c, db_->Prepare("UPDATE jobs SET tasks_leased = MAX(0, tasks_leased - 1) WHERE id = ?"));
  c.Bind(1, job_id);
  GONIO_RETURN_IF_ERROR(c.Run());
  if (give_up) {
    return FailJobLocked(
        job_id,
        absl::StrCat("task ", idx, " (theta ", q.Double(1), ", phi ", q.Double(2), "): ", reason),
        now);
  }
  spdlog::info("task re-queued job={} task={} attempts_used={} max_attempts={}", job_id, idx,
               attempts, options_.max_task_attempts);
  return absl::OkStatus();
}

absl::StatusOr<int> JobStore::SweepLocked(int64_t now) {
  struct Expired {
    std::string job_id;
    int idx;
    int64_t expirations;
  };
  std::vector<Expired> expired;
  {
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare(
               "SELECT t.job_id, t.idx, t.expirations FROM tasks t JOIN jobs j ON j.id = t.job_id "
               "WHERE t.state = 'LEASED' AND t.lease_expiry_ms <= ? AND j.state = 'RUNNING' "
               "ORDER BY j.created_ms, j.rowid, t.idx"));
    q.Bind(1, now);
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(row, q.Step());
      if (!row) break;
      expired.push_back({q.Text(0), static_cast<int>(q.Int(1)), q.Int(2) + 1});
    }
  }
  for (const Expired& e : expired) {
    GONIO_ASSIGN_OR_RETURN(
        u, db_->Prepare(
               "UPDATE tasks SET expirations = expirations + 1 WHERE job_id = ? AND idx = ?"));
    u.Bind(1, e.job_id).Bind(2, int64_t(e.idx));
    GONIO_RETURN_IF_ERROR(u.Run());
    if (options_.metrics != nullptr) options_.metrics->LeaseExpired();
    GONIO_RETURN_IF_ERROR(FailAttemptLocked(
        e.job_id, e.idx,
        absl::StrCat("lease expired ", e.expirations, e.expirations == 1 ? " time" : " times"),
        "expired", now));
  }
  return static_cast<int>(expired.size());
}

absl::StatusOr<int> JobStore::MaybeSweepLocked(int64_t now) {
  // Issue 27: every Lease, Heartbeat, Complete and Fail ran the sweep; the sweeper thread runs it
  // every quarter lease anyway, so a call sweeps only when none has for a while.
  const int64_t interval_ms =
      std::clamp<int64_t>(std::llround(options_.lease_seconds * 250), 1, 100);
  if (now < last_inline_sweep_ms_ + interval_ms && now >= last_inline_sweep_ms_) return 0;
  last_inline_sweep_ms_ = now;
  return SweepLocked(now);
}

absl::StatusOr<int> JobStore::SweepExpiredLeases() {
  int n = 0;
  {
    std::lock_guard lock(mu_);
    RecordHeldFailuresLocked();
    GONIO_ASSIGN_OR_RETURN(tx, Transaction::Begin(db_.get()));
    GONIO_ASSIGN_OR_RETURN(swept, SweepLocked(Now()));
    MarkAliveLocked(Now());
    GONIO_RETURN_IF_ERROR(tx->Commit());
    n = swept;
  }
  if (n > 0) Bump();
  return n;
}

absl::StatusOr<std::optional<proto::Task>> JobStore::LeaseTask(const std::string& worker_id) {
  std::optional<proto::Task> task;
  std::shared_ptr<const JobSpec> spec;
  uint64_t batch = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, BatchedLocked());
    GONIO_ASSIGN_OR_RETURN(known, TouchWorkerLocked(worker_id, now));
    (void)known;
    GONIO_ASSIGN_OR_RETURN(swept, MaybeSweepLocked(now));
    // The oldest job with a queued task (its counters say so without reading task rows), then
    // its lowest queued task through the tasks_queue index: a lease costs the same whatever the
    // size of the job.
    std::optional<Statement> found;
    GONIO_ASSIGN_OR_RETURN(
        jq, db_->Prepare("SELECT id FROM jobs WHERE state IN ('QUEUED', 'RUNNING') AND "
                         "tasks_total > tasks_done + tasks_leased "
                         "ORDER BY priority DESC, created_ms, rowid"));
    GONIO_ASSIGN_OR_RETURN(
        tq, db_->Prepare("SELECT job_id, idx, theta_deg, phi_deg, IFNULL(direction, idx), "
                         "first_ray, end_ray FROM tasks "
                         "WHERE job_id = ? AND state = 'QUEUED' ORDER BY idx LIMIT 1"));
    for (;;) {
      GONIO_ASSIGN_OR_RETURN(jrow, jq.Step());
      if (!jrow) break;
      tq.Reset();
      tq.Bind(1, jq.Text(0));
      GONIO_ASSIGN_OR_RETURN(trow, tq.Step());
      if (trow) {
        found.emplace(std::move(tq));
        break;
      }
    }
    jq.Reset();
    if (!found) {
      // Nothing leased: the worker's touch and a sweep's changes can wait for the batch.
      GONIO_RETURN_IF_ERROR(tx->Commit());
      QueueLocked(tx->batch());
      if (swept > 0) Bump();
      return task;
    }
    Statement& q = *found;
    proto::Task t;
    t.set_job_id(q.Text(0));
    // A piece of a round (issue 31) traces its direction's rays: the direction is its task index.
    const int64_t idx = q.Int(1);
    t.set_task_index(static_cast<uint32_t>(q.Int(4)));
    t.mutable_incident()->set_theta_deg(q.Double(2));
    t.mutable_incident()->set_phi_deg(q.Double(3));
    t.set_first_ray(static_cast<uint64_t>(q.Int(5)));
    t.set_end_ray(static_cast<uint64_t>(q.Int(6)));
    found.reset();
    // Material and plan are copied into the task after the lock is released.
    GONIO_ASSIGN_OR_RETURN(got, SpecLocked(t.job_id()));
    spec = std::move(got);
    t.set_lease_id(RandomId("l-", 16));
    GONIO_ASSIGN_OR_RETURN(
        u, db_->Prepare(
               "UPDATE tasks SET state = 'LEASED', attempts = attempts + 1, lease_id = ?, "
               "worker_id = ?, lease_expiry_ms = ?, leased_ms = ? WHERE job_id = ? AND idx = ?"));
    u.Bind(1, t.lease_id())
        .Bind(2, worker_id)
        .Bind(3, now + int64_t(std::llround(options_.lease_seconds * 1000)))
        .Bind(4, now)
        .Bind(5, t.job_id())
        .Bind(6, idx);
    GONIO_RETURN_IF_ERROR(u.Run());
    GONIO_ASSIGN_OR_RETURN(
        j, db_->Prepare("UPDATE jobs SET tasks_leased = tasks_leased + 1, updated_ms = CASE WHEN "
                        "state = 'QUEUED' THEN ? ELSE updated_ms END, state = 'RUNNING' "
                        "WHERE id = ?"));
    j.Bind(1, now).Bind(2, t.job_id());
    GONIO_RETURN_IF_ERROR(j.Run());
    GONIO_RETURN_IF_ERROR(StartAttemptLocked(t.job_id(), int(idx), t.lease_id(), worker_id, now));
    GONIO_RETURN_IF_ERROR(tx->Commit());
    batch = tx->batch();
    QueueLocked(batch);
    task = std::move(t);
  }
  // The lease is handed out once it is in the store (a restart keeps it).
  GONIO_RETURN_IF_ERROR(AwaitBatch(batch));
  *task->mutable_material() = spec->material;
  *task->mutable_plan() = spec->plan;
  Bump();
  return task;
}

absl::StatusOr<bool> JobStore::Heartbeat(const std::string& worker_id,
                                         const std::string& lease_id) {
  bool alive = false;
  int swept = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, BatchedLocked());
    GONIO_ASSIGN_OR_RETURN(known, TouchWorkerLocked(worker_id, now));
    (void)known;
    GONIO_ASSIGN_OR_RETURN(n, MaybeSweepLocked(now));
    swept = n;
    GONIO_ASSIGN_OR_RETURN(
        u, db_->Prepare(
               "UPDATE tasks SET lease_expiry_ms = ? WHERE lease_id = ? AND worker_id = ? AND "
               "state = 'LEASED' AND job_id IN (SELECT id FROM jobs WHERE state = 'RUNNING')"));
    u.Bind(1, now + int64_t(std::llround(options_.lease_seconds * 1000)))
        .Bind(2, lease_id)
        .Bind(3, worker_id);
    GONIO_RETURN_IF_ERROR(u.Run());
    alive = db_->Changes() > 0;
    GONIO_RETURN_IF_ERROR(tx->Commit());
    // Persisted lazily, with the batch: an extension lost in a crash is given back at restart
    // (every live lease is extended by the downtime).
    QueueLocked(tx->batch());
  }
  if (swept > 0) Bump();
  return alive;
}

absl::StatusOr<bool> JobStore::CompleteTask(const std::string& worker_id,
                                            const std::string& lease_id,
                                            const proto::CaptureTree& tree,
                                            const proto::RoundPiece* piece) {
  // Issue 27: the checks, the material and plan parsing and the tree's serialization ran under
  // the store's one lock, every completion waiting on every other. Now the lease is looked up
  // under the lock, checked and serialized without it, and recorded under it again only if the
  // lease is still the task's.
  std::string job_id;
  int idx = -1;
  int64_t direction = -1, round = 0, first_ray = 0, end_ray = 0;
  std::shared_ptr<const JobSpec> spec;
  {
    std::lock_guard lock(mu_);
    // Read only: the worker is touched with the completion, in its batch.
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare("SELECT t.job_id, t.idx, IFNULL(t.direction, t.idx), t.round, "
                        "t.first_ray, t.end_ray FROM tasks t JOIN jobs j ON j.id = t.job_id "
                        "WHERE t.lease_id = ? AND t.worker_id = ? AND t.state = 'LEASED' AND "
                        "j.state = 'RUNNING'"));
    q.Bind(1, lease_id).Bind(2, worker_id);
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) {
      GONIO_ASSIGN_OR_RETURN(w, db_->Prepare("SELECT 1 FROM workers WHERE id = ?"));
      w.Bind(1, worker_id);
      GONIO_ASSIGN_OR_RETURN(wrow, w.Step());
      if (!wrow) {
        return absl::NotFoundError(
            absl::StrCat("worker_id: worker ", worker_id, " is not registered"));
      }
    }
    if (row) {
      job_id = q.Text(0);
      idx = static_cast<int>(q.Int(1));
      direction = q.Int(2);
      round = q.Int(3);
      first_ray = q.Int(4);
      end_ray = q.Int(5);
      GONIO_ASSIGN_OR_RETURN(got, SpecLocked(job_id));
      spec = std::move(got);
    }
  }
  if (spec == nullptr) {
    spdlog::info("ignored a late or duplicate completion (lease {}, worker {})", lease_id,
                 worker_id);
    return false;
  }
  // Issue 13, B2: a result is checked before it counts, so a forged or broken tree fails this
  // attempt (and names the worker) instead of the whole job at merge, or worse, being served.
  std::string bad;
  if (end_ray > 0) {  // a piece of a round (issue 31): its exits, checked as they parse
    bad = CheckPiece(*spec, uint32_t(direction), uint64_t(first_ray), uint64_t(end_ray), piece);
  } else if (piece != nullptr) {
    bad = absl::StrCat("result is a piece of a round, task ", idx, " is a whole task");
  } else if (tree.task_index() != static_cast<uint32_t>(idx)) {
    bad = absl::StrCat("result is for task ", tree.task_index(), ", leased task ", idx);
  } else if (absl::Status s =
                 storage::CheckCaptureTree(spec->material, spec->plan, uint32_t(idx), tree);
             !s.ok()) {
    bad = std::string(s.message());
  }
  const std::string result = !bad.empty()  ? std::string()
                             : end_ray > 0 ? piece->SerializeAsString()
                                           : tree.SerializeAsString();

  int64_t remaining = -1;
  bool accepted = false;
  uint64_t batch = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, BatchedLocked());
    GONIO_ASSIGN_OR_RETURN(known, TouchWorkerLocked(worker_id, now));
    (void)known;
    GONIO_ASSIGN_OR_RETURN(swept, MaybeSweepLocked(now));
    // Still this worker's lease of a running job (it may have expired, or the job ended,
    // while the tree was checked)?
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare("SELECT t.leased_ms FROM tasks t JOIN jobs j ON j.id = t.job_id "
                        "WHERE t.lease_id = ? AND t.worker_id = ? AND t.state = 'LEASED' AND "
                        "j.state = 'RUNNING'"));
    q.Bind(1, lease_id).Bind(2, worker_id);
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) {
      GONIO_RETURN_IF_ERROR(tx->Commit());
      QueueLocked(tx->batch());
      if (swept > 0) Bump();
      spdlog::info("ignored a late or duplicate completion (lease {}, worker {})", lease_id,
                   worker_id);
      return false;
    }
    const int64_t leased_ms = q.Int(0);
    if (!bad.empty()) {
      GONIO_ASSIGN_OR_RETURN(n, db_->Prepare("SELECT name FROM workers WHERE id = ?"));
      n.Bind(1, worker_id);
      GONIO_ASSIGN_OR_RETURN(nrow, n.Step());
      const std::string name = nrow ? n.Text(0) : std::string("?");
      spdlog::warn("result rejected job={} task={} worker={} worker_name='{}' reason=\"{}\"",
                   job_id, idx, worker_id, name, bad);
      GONIO_RETURN_IF_ERROR(FailAttemptLocked(
          job_id, idx, absl::StrCat("invalid result: ", bad, " (worker '", name, "')"), "refused",
          now));
    } else {
      GONIO_ASSIGN_OR_RETURN(
          u, db_->Prepare("UPDATE tasks SET state = 'DONE', done_ms = ?, lease_expiry_ms = NULL "
                          "WHERE job_id = ? AND idx = ?"));
      u.Bind(1, now).Bind(2, job_id).Bind(3, int64_t(idx));
      GONIO_RETURN_IF_ERROR(u.Run());
      if (end_ray > 0) {
        GONIO_ASSIGN_OR_RETURN(
            r, db_->Prepare("INSERT OR REPLACE INTO round_results (job_id, idx, direction, round, "
                            "first_ray, result) VALUES (?, ?, ?, ?, ?, ?)"));
        r.Bind(1, job_id)
            .Bind(2, int64_t(idx))
            .Bind(3, direction)
            .Bind(4, round)
            .Bind(5, first_ray)
            .BindBlob(6, result);
        GONIO_RETURN_IF_ERROR(r.Run());
      } else {
        GONIO_ASSIGN_OR_RETURN(
            r, db_->Prepare(
                   "INSERT OR REPLACE INTO task_results (job_id, idx, result) VALUES (?, ?, ?)"));
        r.Bind(1, job_id).Bind(2, int64_t(idx)).BindBlob(3, result);
        GONIO_RETURN_IF_ERROR(r.Run());
      }
      GONIO_ASSIGN_OR_RETURN(
          w, db_->Prepare("UPDATE workers SET tasks_completed = tasks_completed + 1 WHERE id = ?"));
      w.Bind(1, worker_id);
      GONIO_RETURN_IF_ERROR(w.Run());
      GONIO_ASSIGN_OR_RETURN(
          j, db_->Prepare("UPDATE jobs SET updated_ms = ?, tasks_done = tasks_done + 1, "
                          "tasks_leased = MAX(0, tasks_leased - 1), "
                          "done_ms_total = done_ms_total + ? WHERE id = ?"));
      j.Bind(1, now).Bind(2, now - leased_ms).Bind(3, job_id);
      GONIO_RETURN_IF_ERROR(j.Run());
      // The round's last piece: merge the direction's pieces and queue its next round, or keep
      // its tree (job_rounds.cpp); in this transaction, so a restart finds one or the other.
      if (end_ray > 0) {
        GONIO_RETURN_IF_ERROR(
            RoundPieceDoneLocked(job_id, *spec, uint32_t(direction), uint32_t(round), now));
      }
      GONIO_ASSIGN_OR_RETURN(
          c, db_->Prepare("SELECT tasks_total - tasks_done FROM jobs WHERE id = ?"));
      c.Bind(1, job_id);
      GONIO_ASSIGN_OR_RETURN(crow, c.Step());
      (void)crow;
      remaining = c.Int(0);
      accepted = true;
      GONIO_RETURN_IF_ERROR(EndAttemptLocked(lease_id, "succeeded", "", now));
    }
    GONIO_RETURN_IF_ERROR(tx->Commit());
    batch = tx->batch();
    QueueLocked(batch);
  }
  // Acknowledged only once committed: a crash after this keeps the result.
  GONIO_RETURN_IF_ERROR(AwaitBatch(batch));
  Bump();
  if (remaining == 0) FinalizeJob(job_id);
  return accepted;
}

absl::StatusOr<std::shared_ptr<const JobStore::JobSpec>> JobStore::SpecLocked(
    const std::string& job_id) {
  if (auto it = specs_.find(job_id); it != specs_.end()) return it->second;
  GONIO_ASSIGN_OR_RETURN(q, db_->Prepare("SELECT material, plan FROM jobs WHERE id = ?"));
  q.Bind(1, job_id);
  GONIO_ASSIGN_OR_RETURN(row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job_id: no job ", job_id));
  auto spec = std::make_shared<JobSpec>();
  if (!spec->material.ParseFromString(q.Blob(0)) || !spec->plan.ParseFromString(q.Blob(1))) {
    return absl::DataLossError(absl::StrCat("job ", job_id, ": stored job unreadable"));
  }
  // Running jobs only are looked up here, and a coordinator runs few at once; forget them all
  // past a bound rather than track each job's end everywhere it can end.
  if (specs_.size() >= 256) specs_.clear();
  specs_.emplace(job_id, spec);
  return std::shared_ptr<const JobSpec>(std::move(spec));
}

absl::Status JobStore::FailTask(const std::string& worker_id, const std::string& lease_id,
                                const std::string& reason_in, bool released) {
  const std::string reason =
      reason_in.empty() ? std::string("failed without a reason") : reason_in.substr(0, kMaxReason);
  uint64_t batch = 0;
  {
    std::lock_guard lock(mu_);
    const int64_t now = Now();
    GONIO_ASSIGN_OR_RETURN(tx, BatchedLocked());
    GONIO_ASSIGN_OR_RETURN(known, TouchWorkerLocked(worker_id, now));
    (void)known;
    GONIO_RETURN_IF_ERROR(MaybeSweepLocked(now).status());
    GONIO_ASSIGN_OR_RETURN(
        q, db_->Prepare("SELECT t.job_id, t.idx FROM tasks t JOIN jobs j ON j.id = t.job_id "
                        "WHERE t.lease_id = ? AND t.worker_id = ? AND t.state = 'LEASED' AND "
                        "j.state = 'RUNNING'"));
    q.Bind(1, lease_id).Bind(2, worker_id);
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (row && released) {
      const std::string job_id = q.Text(0);
      const int64_t idx = q.Int(1);
      GONIO_ASSIGN_OR_RETURN(
          u, db_->Prepare("UPDATE tasks SET state = 'QUEUED', attempts = MAX(0, attempts - 1), "
                          "last_error = ?, lease_id = NULL, lease_expiry_ms = NULL "
                          "WHERE job_id = ? AND idx = ?"));
      u.Bind(1, "handed back: " + reason).Bind(2, job_id).Bind(3, idx);
      GONIO_RETURN_IF_ERROR(u.Run());
      GONIO_ASSIGN_OR_RETURN(
          c, db_->Prepare("UPDATE jobs SET tasks_leased = MAX(0, tasks_leased - 1) WHERE id = ?"));
      c.Bind(1, job_id);
      GONIO_RETURN_IF_ERROR(c.Run());
      GONIO_RETURN_IF_ERROR(EndAttemptLocked(lease_id, "released", reason, now));
      // tests/deploy (graceful stop, Slurm) look for "handed back by worker".
      spdlog::info("task handed back by worker job={} task={} worker={} reason=\"{}\"", job_id, idx,
                   worker_id, reason);
    } else if (row) {
      GONIO_RETURN_IF_ERROR(
          FailAttemptLocked(q.Text(0), static_cast<int>(q.Int(1)), reason, "failed", now));
    }
    GONIO_RETURN_IF_ERROR(tx->Commit());
    batch = tx->batch();
    QueueLocked(batch);
  }
  GONIO_RETURN_IF_ERROR(AwaitBatch(batch));
  Bump();
  return absl::OkStatus();
}

absl::StatusOr<std::vector<proto::WorkerInfo>> JobStore::ListWorkers() {
  std::lock_guard lock(mu_);
  const int64_t now = Now();
  // Workers of earlier runs that went away linger in the table; show the ones seen lately.
  const int64_t horizon_ms = std::max<int64_t>(60'000, std::llround(options_.lease_seconds * 2000));
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare(
             "SELECT w.id, w.name, w.threads, w.last_seen_ms, w.tasks_completed, t.job_id, t.idx "
             "FROM workers w LEFT JOIN tasks t ON t.worker_id = w.id AND t.state = 'LEASED' AND "
             "t.job_id IN (SELECT id FROM jobs WHERE state = 'RUNNING') "
             "WHERE w.last_seen_ms >= ? ORDER BY w.registered_ms, w.rowid, t.job_id, t.idx"));
  q.Bind(1, now - horizon_ms);
  std::vector<proto::WorkerInfo> out;
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) break;
    if (!out.empty() && out.back().worker_id() == q.Text(0)) continue;  // one lease shown
    proto::WorkerInfo w;
    w.set_worker_id(q.Text(0));
    w.set_name(q.Text(1));
    w.set_threads(static_cast<uint32_t>(q.Int(2)));
    w.set_last_seen_unix_ms(q.Int(3));
    w.set_tasks_completed(static_cast<uint64_t>(q.Int(4)));
    if (!q.IsNull(5)) {
      w.set_busy(true);
      w.set_current_job_id(q.Text(5));
      w.set_current_task_index(static_cast<uint32_t>(q.Int(6)));
    }
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace gonio::server
