// The gRPC edge of the coordinator: three services that translate between protos, JobStore calls
// and grpc::Status, plus health, reflection and the lease sweeper.
#include "gonio/server/coordinator.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "auth.h"
#include "gonio/proto/channel.h"
#include "gonio/proto/plan.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "google/protobuf/text_format.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "job_store.h"
#include "metrics.h"
#include "metrics_http.h"
#include "query_cache.h"
#include "rpc_metrics.h"
#include "spdlog/spdlog.h"

namespace gonio::server {
namespace {

constexpr uint32_t kDefaultChunkBytes = 1 << 20;
// Download chunks are clamped to this range: tiny chunks would make a client cost the server a
// message per byte, huge ones would exceed clients' default 4 MiB receive limit.
constexpr uint32_t kMinChunkBytes = 1 << 10;
constexpr uint32_t kMaxChunkBytes = 4 << 20;
constexpr double kWatchPollSeconds = 0.2;
// List pages (issue 27): a page of 500 statuses with the longest names and errors the store
// allows stays near 2.5 MB, inside any client's default 4 MiB receive limit.
constexpr int kDefaultListLimit = 100;
constexpr uint32_t kMaxListLimit = 500;
// Idle server threads kept polling for calls (see Init).
constexpr int kMaxPollers = 256;

grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  // absl::StatusCode and grpc::StatusCode share their numbering (both are google.rpc.Code).
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

grpc::Status Invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

grpc::Status RequireId(const std::string& id, const char* field) {
  if (id.empty()) return Invalid(absl::StrCat(field, ": must be set"));
  if (id.size() > 128) return Invalid(absl::StrCat(field, ": too long"));
  return grpc::Status::OK;
}

bool IsFinal(proto::JobState s) {
  return s == proto::SUCCEEDED || s == proto::FAILED || s == proto::CANCELLED;
}

// What a watcher sees change; the ETA alone moving does not warrant a message.
std::string WatchKey(const proto::JobStatus& s) {
  return absl::StrCat(s.state(), "/", s.tasks_done(), "/", s.tasks_running(), "/", s.error(), "/",
                      s.database_bytes());
}

// Issue 13, B6: the bytes of a finished job's database are checked against the sha256 recorded
// when the merge wrote them before anything is served from it.
grpc::Status VerifyArtifact(const std::string& job_id, const JobArtifact& a) {
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(a.path, ec);
  if (!ec && size != a.bytes) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS,
                        absl::StrCat("job ", job_id, ": its BRDF database is ",
                                     size < a.bytes ? "truncated" : "longer than written", " (",
                                     size, " bytes, ", a.bytes, " recorded)"));
  }
  absl::StatusOr<std::string> sha = storage::FileSha256(a.path);
  if (!sha.ok()) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS,
                        absl::StrCat("job ", job_id, ": its BRDF database does not read: ",
                                     sha.status().message()));
  }
  if (*sha != a.sha256) {
    spdlog::error("job {}: {} changed on disk: sha256 {}, recorded {}", job_id, a.path, *sha,
                  a.sha256);
    return grpc::Status(grpc::StatusCode::DATA_LOSS,
                        absl::StrCat("job ", job_id, ": its BRDF database changed on disk (sha256 ",
                                     *sha, ", recorded ", a.sha256,
                                     "); restore it from a backup or submit the job again"));
  }
  return grpc::Status::OK;
}

// Who may see and change which job (issue 27). Without tokens everyone may do everything. With
// tokens an admin may act on any job; a client sees (status, list, watch, detail, logs,
// download, queries) its own jobs and those of the names it shares a group with (server/auth.h),
// and changes (cancel, priority, retry, delete) its own only. An unknown job is NOT_FOUND naming
// it, whoever asks.
class JobAccess {
 public:
  JobAccess(JobStore* store, TokenTable* tokens) : store_(store), tokens_(tokens) {}

  // OK when the caller may read job `job_id`; `verb` names the act in the refusal.
  grpc::Status MaySee(const grpc::ServerContext& ctx, const std::string& job_id,
                      const char* verb) const {
    return Check(ctx, job_id, verb, /*change=*/false);
  }
  // OK when the caller may change job `job_id`: its owner or an admin.
  grpc::Status MayChange(const grpc::ServerContext& ctx, const std::string& job_id,
                         const char* verb) const {
    return Check(ctx, job_id, verb, /*change=*/true);
  }
  // The owners whose jobs the caller may list; nullopt: every job.
  grpc::Status VisibleOwners(const grpc::ServerContext& ctx,
                             std::optional<std::set<std::string>>* owners) const {
    owners->reset();
    if (tokens_ == nullptr) return grpc::Status::OK;
    const std::optional<Caller> caller = CallerOf(ctx, tokens_);
    if (!caller) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "no valid token");
    if (caller->role != Role::kAdmin) *owners = tokens_->Peers(*caller);
    return grpc::Status::OK;
  }

 private:
  grpc::Status Check(const grpc::ServerContext& ctx, const std::string& job_id, const char* verb,
                     bool change) const {
    if (tokens_ == nullptr) return grpc::Status::OK;
    const std::optional<Caller> caller = CallerOf(ctx, tokens_);
    if (!caller) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "no valid token");
    absl::StatusOr<std::string> owner = store_->JobOwner(job_id);
    if (!owner.ok()) return ToGrpc(owner.status());
    if (caller->role == Role::kAdmin || *owner == caller->name) return grpc::Status::OK;
    if (!change && tokens_->Peers(*caller).count(*owner) != 0) return grpc::Status::OK;
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        absl::StrCat(caller->name, " may not ", verb, " job ", job_id, " of ",
                                     owner->empty() ? "no one" : *owner, ": a client may ", verb,
                                     " only its own", change ? "" : " (and its groups')", " jobs"));
  }

  JobStore* store_;
  TokenTable* tokens_;
};

class JobServiceImpl final : public proto::JobService::Service {
 public:
  JobServiceImpl(JobStore* store, const std::atomic<bool>* stopping, int max_watch_streams,
                 TokenTable* tokens)
      : store_(store),
        stopping_(stopping),
        max_watch_streams_(max_watch_streams),
        tokens_(tokens),
        access_(store, tokens) {}

  grpc::Status Submit(grpc::ServerContext* ctx, const proto::SubmitRequest* req,
                      proto::SubmitResponse* resp) override {
    std::string owner;
    if (tokens_ != nullptr) {
      const std::optional<Caller> caller = CallerOf(*ctx, tokens_);
      if (!caller) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "no valid token");
      owner = caller->name;
    }
    absl::StatusOr<std::string> id =
        store_->SubmitJob(req->material(), req->plan(), owner, req->priority(), req->sweep_id());
    if (!id.ok()) return ToGrpc(id.status());
    resp->set_job_id(*id);
    return grpc::Status::OK;
  }

  grpc::Status Get(grpc::ServerContext* ctx, const proto::GetJobRequest* req,
                   proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "see"); !s.ok()) return s;
    absl::StatusOr<proto::JobStatus> st = store_->GetJob(req->job_id());
    if (!st.ok()) return ToGrpc(st.status());
    AddOwner(&*st);
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status List(grpc::ServerContext* ctx, const proto::ListJobsRequest* req,
                    proto::ListJobsResponse* resp) override {
    std::optional<std::set<std::string>> owners;
    if (grpc::Status s = access_.VisibleOwners(*ctx, &owners); !s.ok()) return s;
    if (req->limit() > kMaxListLimit) {
      return Invalid(absl::StrCat("limit: at most ", kMaxListLimit, " jobs per page, got ",
                                  req->limit(), "; follow next_page_token for more"));
    }
    if (req->page_token().size() > 128) return Invalid("page_token: too long");
    const int limit = req->limit() == 0 ? kDefaultListLimit : int(req->limit());
    absl::StatusOr<std::vector<proto::JobStatus>> jobs = store_->ListJobs(
        owners, req->page_token(), limit, resp->mutable_next_page_token(), req->newest_first());
    if (!jobs.ok()) return ToGrpc(jobs.status());
    for (proto::JobStatus& j : *jobs) *resp->add_jobs() = std::move(j);
    return grpc::Status::OK;
  }

  grpc::Status Watch(grpc::ServerContext* ctx, const proto::WatchJobRequest* req,
                     grpc::ServerWriter<proto::JobStatus>* writer) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "watch"); !s.ok()) return s;
    // Each stream holds a server thread for its whole life: cap them.
    struct Slot {
      std::atomic<int>* n;
      ~Slot() { n->fetch_sub(1); }
    } slot{&watch_streams_};
    if (watch_streams_.fetch_add(1) >= max_watch_streams_) {
      return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          absl::StrCat("at most ", max_watch_streams_,
                                       " Watch streams at once (the coordinator's "
                                       "--max-watch-streams); poll with Get instead"));
    }
    std::string last_key;
    for (;;) {
      // Read the counter before the status, so a change in between wakes the wait at once.
      const uint64_t seen = store_->ChangeCount();
      absl::StatusOr<proto::JobStatus> st = store_->GetJob(req->job_id());
      if (!st.ok()) return ToGrpc(st.status());
      const std::string key = WatchKey(*st);
      if (key != last_key) {
        AddOwner(&*st);
        if (!writer->Write(*st)) return grpc::Status(grpc::StatusCode::CANCELLED, "client gone");
        last_key = key;
      }
      if (IsFinal(st->state())) return grpc::Status::OK;
      if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client gone");
      if (stopping_->load()) {
        return grpc::Status(grpc::StatusCode::UNAVAILABLE, "coordinator shutting down");
      }
      store_->WaitForChange(seen, kWatchPollSeconds);
    }
  }

  grpc::Status Cancel(grpc::ServerContext* ctx, const proto::CancelJobRequest* req,
                      proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MayChange(*ctx, req->job_id(), "cancel"); !s.ok()) return s;
    absl::StatusOr<proto::JobStatus> st = store_->CancelJob(req->job_id());
    if (!st.ok()) return ToGrpc(st.status());
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status SetPriority(grpc::ServerContext* ctx, const proto::SetPriorityRequest* req,
                           proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MayChange(*ctx, req->job_id(), "change the priority of");
        !s.ok()) {
      return s;
    }
    absl::StatusOr<proto::JobStatus> st = store_->SetPriority(req->job_id(), req->priority());
    if (!st.ok()) return ToGrpc(st.status());
    AddOwner(&*st);
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status Retry(grpc::ServerContext* ctx, const proto::RetryJobRequest* req,
                     proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MayChange(*ctx, req->job_id(), "retry"); !s.ok()) return s;
    absl::StatusOr<proto::JobStatus> st = store_->RetryJob(req->job_id());
    if (!st.ok()) return ToGrpc(st.status());
    AddOwner(&*st);
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status Delete(grpc::ServerContext* ctx, const proto::DeleteJobRequest* req,
                      proto::DeleteJobResponse*) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MayChange(*ctx, req->job_id(), "delete"); !s.ok()) return s;
    return ToGrpc(store_->DeleteJob(req->job_id()));
  }

  grpc::Status GetJobLogs(grpc::ServerContext* ctx, const proto::GetJobLogsRequest* req,
                          proto::JobLogs* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "read the logs of"); !s.ok()) return s;
    absl::StatusOr<proto::JobLogs> logs = store_->JobLogs(
        req->job_id(), req->has_task() ? std::optional<uint32_t>(req->task()) : std::nullopt);
    if (!logs.ok()) return ToGrpc(logs.status());
    *resp = std::move(*logs);
    return grpc::Status::OK;
  }

  grpc::Status Detail(grpc::ServerContext* ctx, const proto::JobDetailRequest* req,
                      proto::JobDetail* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "see"); !s.ok()) return s;
    absl::StatusOr<proto::JobDetail> d = store_->GetJobDetail(req->job_id());
    if (!d.ok()) return ToGrpc(d.status());
    AddOwner(d->mutable_status());
    google::protobuf::TextFormat::PrintToString(d->material(), d->mutable_material_text());
    // Each task's attempts from the attempt log (issue 13), the one reader of it.
    absl::StatusOr<proto::JobLogs> logs = store_->JobLogs(req->job_id());
    if (!logs.ok()) return ToGrpc(logs.status());
    for (proto::TaskLog& log : *logs->mutable_tasks()) {
      if (log.task_index() >= uint32_t(d->tasks_size())) continue;
      *d->mutable_tasks(int(log.task_index()))->mutable_attempt_log() =
          std::move(*log.mutable_attempts());
    }
    *resp = std::move(*d);
    return grpc::Status::OK;
  }

  grpc::Status ListWorkers(grpc::ServerContext* ctx, const proto::ListWorkersRequest*,
                           proto::ListWorkersResponse* resp) override {
    // Issue 27, isolation: a worker busy on a job the caller may not see shows as busy, without
    // the job's id or task (the dashboard's worker list is this call too).
    std::optional<std::set<std::string>> owners;
    if (grpc::Status s = access_.VisibleOwners(*ctx, &owners); !s.ok()) return s;
    absl::StatusOr<std::vector<proto::WorkerInfo>> workers = store_->ListWorkers();
    if (!workers.ok()) return ToGrpc(workers.status());
    if (owners) {
      for (proto::WorkerInfo& w : *workers) {
        if (w.current_job_id().empty()) continue;
        const absl::StatusOr<std::string> owner = store_->JobOwner(w.current_job_id());
        if (!owner.ok() || owners->count(*owner) == 0) {
          w.clear_current_job_id();
          w.clear_current_task_index();
        }
      }
    }
    for (proto::WorkerInfo& w : *workers) *resp->add_workers() = std::move(w);
    return grpc::Status::OK;
  }

 private:
  // JobStatus.owner, from the job_owners table (issue 13).
  void AddOwner(proto::JobStatus* st) {
    if (absl::StatusOr<std::string> owner = store_->JobOwner(st->job_id()); owner.ok()) {
      st->set_owner(*owner);
    }
  }

  JobStore* store_;
  const std::atomic<bool>* stopping_;
  const int max_watch_streams_;
  std::atomic<int> watch_streams_{0};
  TokenTable* tokens_;  // null: no tokens, every caller may do everything
  JobAccess access_;
};

class WorkerServiceImpl final : public proto::WorkerService::Service {
 public:
  explicit WorkerServiceImpl(JobStore* store) : store_(store) {}

  grpc::Status Register(grpc::ServerContext*, const proto::RegisterRequest* req,
                        proto::RegisterResponse* resp) override {
    const std::string name = req->name().empty() ? std::string("unnamed") : req->name();
    absl::StatusOr<std::string> id = store_->RegisterWorker(name, req->threads());
    if (!id.ok()) return ToGrpc(id.status());
    resp->set_worker_id(*id);
    resp->set_lease_seconds(store_->lease_seconds());
    resp->set_heartbeat_seconds(store_->heartbeat_seconds());
    return grpc::Status::OK;
  }

  grpc::Status Lease(grpc::ServerContext*, const proto::LeaseRequest* req,
                     proto::LeaseResponse* resp) override {
    if (grpc::Status s = RequireId(req->worker_id(), "worker_id"); !s.ok()) return s;
    absl::StatusOr<std::optional<proto::Task>> task = store_->LeaseTask(req->worker_id());
    if (!task.ok()) return ToGrpc(task.status());
    if (task->has_value()) {
      *resp->mutable_task() = std::move(**task);
    } else {
      resp->set_retry_after_seconds(store_->idle_retry_seconds());
    }
    return grpc::Status::OK;
  }

  grpc::Status Heartbeat(grpc::ServerContext*, const proto::HeartbeatRequest* req,
                         proto::HeartbeatResponse* resp) override {
    if (grpc::Status s = RequireId(req->worker_id(), "worker_id"); !s.ok()) return s;
    absl::StatusOr<bool> alive = store_->Heartbeat(req->worker_id(), req->lease_id());
    if (!alive.ok()) return ToGrpc(alive.status());
    resp->set_keep_going(*alive);
    return grpc::Status::OK;
  }

  grpc::Status Complete(grpc::ServerContext*, const proto::CompleteRequest* req,
                        proto::CompleteResponse* resp) override {
    if (grpc::Status s = RequireId(req->worker_id(), "worker_id"); !s.ok()) return s;
    absl::StatusOr<bool> accepted = store_->CompleteTask(
        req->worker_id(), req->lease_id(), req->tree(), req->has_piece() ? &req->piece() : nullptr);
    if (!accepted.ok()) return ToGrpc(accepted.status());
    resp->set_accepted(*accepted);
    return grpc::Status::OK;
  }

  grpc::Status Fail(grpc::ServerContext*, const proto::FailRequest* req,
                    proto::FailResponse*) override {
    if (grpc::Status s = RequireId(req->worker_id(), "worker_id"); !s.ok()) return s;
    return ToGrpc(
        store_->FailTask(req->worker_id(), req->lease_id(), req->reason(), req->released()));
  }

 private:
  JobStore* store_;
};

grpc::Status CheckDirection(const proto::Direction& d, const std::string& field) {
  if (!std::isfinite(d.theta_deg()) || d.theta_deg() < 0 || d.theta_deg() > 180) {
    return Invalid(absl::StrCat(field, ".theta_deg: must be in [0, 180], got ", d.theta_deg()));
  }
  if (!std::isfinite(d.phi_deg())) return Invalid(absl::StrCat(field, ".phi_deg: must be finite"));
  return grpc::Status::OK;
}

// The checks every batched call shares: the job id, the batch size, the directions' syntax and,
// when given, that `outgoing` pairs up with `incoming`.
grpc::Status CheckBatch(const std::string& job_id,
                        const google::protobuf::RepeatedPtrField<proto::Direction>& in,
                        const google::protobuf::RepeatedPtrField<proto::Direction>* out,
                        int max_batch) {
  if (grpc::Status s = RequireId(job_id, "job_id"); !s.ok()) return s;
  if (out != nullptr && in.size() != out->size()) {
    return Invalid(absl::StrCat("outgoing: ", out->size(), " directions for ", in.size(),
                                " incoming ones; they pair up"));
  }
  if (in.size() > max_batch) {
    return Invalid(absl::StrCat("incoming: at most ", max_batch, " directions per call, got ",
                                in.size(), "; send fewer per call"));
  }
  for (int i = 0; i < in.size(); ++i) {
    if (grpc::Status s = CheckDirection(in[i], absl::StrCat("incoming[", i, "]")); !s.ok()) {
      return s;
    }
    if (out != nullptr) {
      if (grpc::Status s = CheckDirection((*out)[i], absl::StrCat("outgoing[", i, "]")); !s.ok()) {
        return s;
      }
    }
  }
  return grpc::Status::OK;
}

Vec3 ToVec(const proto::Direction& d) { return DirectionFromAngles(d.theta_deg(), d.phi_deg()); }

class BrdfServiceImpl final : public proto::BrdfService::Service {
 public:
  BrdfServiceImpl(JobStore* store, const CoordinatorOptions& options, TokenTable* tokens)
      : store_(store),
        access_(store, tokens),
        max_message_bytes_(options.max_message_bytes),
        max_batch_(options.max_batch),
        queries_(options.query_cache_entries) {}

  grpc::Status Describe(grpc::ServerContext* ctx, const proto::DescribeRequest* req,
                        proto::DescribeResponse* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "describe"); !s.ok()) return s;
    absl::StatusOr<JobArtifact> a = store_->GetArtifact(req->job_id());
    if (!a.ok()) return ToGrpc(a.status());
    resp->set_job_id(req->job_id());
    *resp->mutable_material() = a->material;
    *resp->mutable_plan() = a->plan;
    for (const proto::WavelengthBin& b : proto::WavelengthBins(a->plan)) {
      resp->add_wavelength_nm(b.center_nm);
    }
    for (const proto::Direction& d : proto::IncidentDirections(a->plan)) {
      *resp->add_incident() = d;
    }
    resp->set_database_bytes(a->bytes);
    resp->set_sha256(a->sha256);
    resp->set_records(a->records);
    return grpc::Status::OK;
  }

  grpc::Status Download(grpc::ServerContext* ctx, const proto::DownloadRequest* req,
                        grpc::ServerWriter<proto::DownloadChunk>* writer) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (grpc::Status s = access_.MaySee(*ctx, req->job_id(), "download"); !s.ok()) return s;
    absl::StatusOr<JobArtifact> a = store_->GetArtifact(req->job_id());
    if (!a.ok()) return ToGrpc(a.status());
    if (grpc::Status s = VerifyArtifact(req->job_id(), *a); !s.ok()) return s;
    const uint32_t chunk_bytes =
        req->chunk_bytes() == 0 ? kDefaultChunkBytes
                                : std::clamp(req->chunk_bytes(), kMinChunkBytes, kMaxChunkBytes);
    std::ifstream in(a->path, std::ios::binary);
    if (!in) {
      return grpc::Status(grpc::StatusCode::DATA_LOSS,
                          absl::StrCat("job ", req->job_id(), ": database file is missing"));
    }
    in.seekg(0, std::ios::end);
    if (static_cast<uint64_t>(in.tellg()) != a->bytes) {
      return grpc::Status(grpc::StatusCode::DATA_LOSS,
                          absl::StrCat("job ", req->job_id(), ": database file changed size"));
    }
    in.seekg(0);
    std::string buf(chunk_bytes, '\0');
    uint64_t offset = 0;
    while (offset < a->bytes) {
      if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client gone");
      const uint64_t n = std::min<uint64_t>(chunk_bytes, a->bytes - offset);
      if (!in.read(buf.data(), static_cast<std::streamsize>(n))) {
        return grpc::Status(grpc::StatusCode::DATA_LOSS,
                            absl::StrCat("job ", req->job_id(), ": short read at ", offset));
      }
      proto::DownloadChunk chunk;
      chunk.set_offset(offset);
      chunk.set_data(buf.data(), n);
      chunk.set_total_bytes(a->bytes);
      chunk.set_sha256(a->sha256);
      if (!writer->Write(chunk)) return grpc::Status(grpc::StatusCode::CANCELLED, "client gone");
      offset += n;
    }
    return grpc::Status::OK;
  }

  grpc::Status Evaluate(grpc::ServerContext* ctx, const proto::EvaluateRequest* req,
                        proto::EvaluateResponse* resp) override {
    if (grpc::Status s = CheckBatch(req->job_id(), req->incoming(), &req->outgoing(), max_batch_);
        !s.ok()) {
      return s;
    }
    std::shared_ptr<const storage::BrdfQuery> q;
    if (grpc::Status s = Prepare(*ctx, req->job_id(), req->incoming(), 8, &q); !s.ok()) return s;
    *resp->mutable_wavelength_nm() = {q->wavelength_nm().begin(), q->wavelength_nm().end()};
    if (req->mueller() && !q->polarimetric()) {
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                          absl::StrCat("mueller: job ", req->job_id(),
                                       " holds no Mueller matrices (submit it with "
                                       "--polarimetric)"));
    }
    for (int i = 0; i < req->incoming_size(); ++i) {
      if (req->mueller()) {
        // As `gonio eval DB --mueller`: the incident direction by its angles, the outgoing one
        // as the unit vector of its angles, so the two agree bit for bit.
        google::protobuf::RepeatedField<double>* m = resp->add_mueller()->mutable_value();
        m->Resize(16 * q->bins(), 0.0);
        if (absl::Status st =
                q->EvaluateMueller(req->incoming(i), ToVec(req->outgoing(i)), m->mutable_data());
            !st.ok()) {
          return Item(st, "pair", i);
        }
      }
      google::protobuf::RepeatedField<double>* v = resp->add_value()->mutable_value();
      v->Resize(q->bins(), 0.0);
      if (absl::Status st =
              q->Evaluate(ToVec(req->incoming(i)), ToVec(req->outgoing(i)), v->mutable_data());
          !st.ok()) {
        return Item(st, "pair", i);
      }
    }
    return grpc::Status::OK;
  }

  grpc::Status Sample(grpc::ServerContext* ctx, const proto::SampleRequest* req,
                      proto::SampleResponse* resp) override {
    if (grpc::Status s = CheckBatch(req->job_id(), req->incoming(), nullptr, max_batch_); !s.ok()) {
      return s;
    }
    if (int64_t(req->u_size()) != 3 * int64_t(req->incoming_size())) {
      return Invalid(absl::StrCat("u: ", req->u_size(), " numbers for ", req->incoming_size(),
                                  " incoming directions; three per direction"));
    }
    for (int i = 0; i < req->u_size(); ++i) {
      if (!(req->u(i) >= 0 && req->u(i) < 1)) {
        return Invalid(absl::StrCat("u[", i, "]: must be in [0, 1), got ", req->u(i)));
      }
    }
    std::shared_ptr<const storage::BrdfQuery> q;
    // A sample carries its spectrum plus a direction twice, a pdf and a flag.
    if (grpc::Status s = Prepare(*ctx, req->job_id(), req->incoming(), 72, &q); !s.ok()) return s;
    *resp->mutable_wavelength_nm() = {q->wavelength_nm().begin(), q->wavelength_nm().end()};
    for (int i = 0; i < req->incoming_size(); ++i) {
      proto::SampleResult* out = resp->add_sample();
      absl::StatusOr<storage::BrdfSample> s =
          q->Sample(ToVec(req->incoming(i)), req->u(3 * i), req->u(3 * i + 1), req->u(3 * i + 2));
      if (absl::IsNotFound(s.status())) continue;  // no light here: found = false
      if (!s.ok()) return Item(s.status(), "incoming", i);
      out->set_found(true);
      *out->mutable_direction() = storage::AnglesOf(s->direction);
      out->set_x(s->direction.x);
      out->set_y(s->direction.y);
      out->set_z(s->direction.z);
      out->mutable_value()->Add(s->value.begin(), s->value.end());
      out->set_pdf(s->pdf);
    }
    return grpc::Status::OK;
  }

  grpc::Status Pdf(grpc::ServerContext* ctx, const proto::PdfRequest* req,
                   proto::PdfResponse* resp) override {
    if (grpc::Status s = CheckBatch(req->job_id(), req->incoming(), &req->outgoing(), max_batch_);
        !s.ok()) {
      return s;
    }
    std::shared_ptr<const storage::BrdfQuery> q;
    if (grpc::Status s = Prepare(*ctx, req->job_id(), req->incoming(), 0, &q); !s.ok()) return s;
    resp->mutable_pdf()->Reserve(req->incoming_size());
    for (int i = 0; i < req->incoming_size(); ++i) {
      absl::StatusOr<double> p = q->Pdf(ToVec(req->incoming(i)), ToVec(req->outgoing(i)));
      if (!p.ok()) return Item(p.status(), "pair", i);
      resp->add_pdf(*p);
    }
    return grpc::Status::OK;
  }

  grpc::Status Albedo(grpc::ServerContext* ctx, const proto::AlbedoRequest* req,
                      proto::AlbedoResponse* resp) override {
    google::protobuf::RepeatedPtrField<proto::Direction> in;
    *in.Add() = req->incident();
    if (grpc::Status s = CheckDirection(req->incident(), "incident"); !s.ok()) return s;
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    std::shared_ptr<const storage::BrdfQuery> q;
    if (grpc::Status s = Prepare(*ctx, req->job_id(), in, 8, &q); !s.ok()) {
      // Prepare names the batch's item; a single direction is the request's `incident`.
      return grpc::Status(s.error_code(),
                          absl::StrReplaceAll(s.error_message(), {{"incoming[0]", "incident"}}));
    }
    absl::StatusOr<storage::Albedo> a = q->AlbedoAt(req->incident());
    if (!a.ok()) return ToGrpc(a.status());
    resp->mutable_wavelength_nm()->Add(a->wavelength_nm.begin(), a->wavelength_nm.end());
    resp->mutable_reflectance()->Add(a->reflectance.begin(), a->reflectance.end());
    resp->mutable_transmittance()->Add(a->transmittance.begin(), a->transmittance.end());
    // Error bars: the records' Monte Carlo variances summed at the nearest sampled direction
    // (the records are treated as independent; neighbouring cells' ratios are weakly correlated).
    const Vec3 v = ToVec(req->incident());
    const proto::IncidentSample* nearest = nullptr;
    double best = -2;
    for (const proto::IncidentSample& s : q->sphere().incident()) {
      const Vec3 d = ToVec(s.incident());
      const double c = d.x * v.x + d.y * v.y + d.z * v.z;
      if (c > best) best = c, nearest = &s;
    }
    std::vector<double> var[2];
    for (std::vector<double>& x : var) x.assign(a->wavelength_nm.size(), 0.0);
    if (nearest != nullptr) {
      for (const proto::CellRecord& r : nearest->records()) {
        std::vector<double>& x = var[r.transmitted() ? 1 : 0];
        for (int b = 0; b < r.variance_size() && b < int(x.size()); ++b) x[b] += r.variance(b);
      }
    }
    for (double x : var[0]) resp->add_reflectance_stddev(std::sqrt(std::max(0.0, x)));
    for (double x : var[1]) resp->add_transmittance_stddev(std::sqrt(std::max(0.0, x)));
    return grpc::Status::OK;
  }

 private:
  // The job's query, loaded once: the artifact's path from the store, then the file.
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> Query(const std::string& job_id) {
    return queries_.Get(job_id, [&]() -> absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> {
      absl::StatusOr<JobArtifact> a = store_->GetArtifact(job_id);
      if (!a.ok()) return a.status();
      if (grpc::Status s = VerifyArtifact(job_id, *a); !s.ok()) {
        return absl::DataLossError(s.error_message());
      }
      absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(a->path);
      if (!db.ok()) {
        // The coordinator wrote this file: whatever is wrong with it now is lost data, not the
        // caller's input.
        spdlog::error("job {}: {}", job_id, db.status().ToString());
        return absl::DataLossError(absl::StrCat(
            "job ", job_id, ": its BRDF database does not read: ", db.status().message()));
      }
      return storage::BrdfQuery::Create(std::move(db->sphere));
    });
  }

  // Loads the job's query, checks every incoming direction against its sampled range and that
  // the reply (`bytes_per_item` plus the spectrum per direction) fits in a message.
  grpc::Status Prepare(const grpc::ServerContext& ctx, const std::string& job_id,
                       const google::protobuf::RepeatedPtrField<proto::Direction>& in,
                       size_t bytes_per_item, std::shared_ptr<const storage::BrdfQuery>* q) {
    if (grpc::Status s = access_.MaySee(ctx, job_id, "query"); !s.ok()) return s;
    absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> loaded = Query(job_id);
    if (!loaded.ok()) return ToGrpc(loaded.status());
    *q = std::move(*loaded);
    const size_t spectrum = bytes_per_item == 0 ? 0 : size_t((*q)->bins()) * 8 + 8;
    const size_t reply_bytes = size_t(in.size()) * (bytes_per_item + spectrum + 8);
    if (reply_bytes > max_message_bytes_ / 2) {
      return Invalid(absl::StrCat("incoming: ", in.size(),
                                  " directions make a reply too big; send fewer per call"));
    }
    for (int i = 0; i < in.size(); ++i) {
      if (absl::Status st = (*q)->CheckIncident(ToVec(in[i])); !st.ok()) {
        if (st.code() == absl::StatusCode::kOutOfRange) {
          return Invalid(absl::StrCat("incoming[", i, "].theta_deg: ", st.message()));
        }
        return Item(st, "incoming", i);
      }
    }
    return grpc::Status::OK;
  }

  // An error about item i of a batch, its code kept.
  static grpc::Status Item(const absl::Status& st, const char* what, int i) {
    return grpc::Status(static_cast<grpc::StatusCode>(st.code()),
                        absl::StrCat(what, "[", i, "]: ", st.message()));
  }

  JobStore* store_;
  JobAccess access_;
  size_t max_message_bytes_;
  int max_batch_;
  LoadingCache<storage::BrdfQuery> queries_;
};

class CoordinatorImpl final : public CoordinatorServer {
 public:
  ~CoordinatorImpl() override { Shutdown(); }

  absl::Status Init(const CoordinatorOptions& options) {
    options_ = options;
    if (options_.max_message_bytes < (1u << 20) || options_.max_message_bytes > (1u << 30)) {
      return absl::InvalidArgumentError("max_message_bytes: must be in [1 MiB, 1 GiB]");
    }
    if (options_.max_batch < 1 || options_.max_batch > (1 << 24)) {
      return absl::InvalidArgumentError("max_batch: must be in [1, 16777216]");
    }
    if (options_.query_cache_entries < 1) {
      return absl::InvalidArgumentError("query_cache_entries: must be at least 1");
    }
    JobStoreOptions so;
    so.data_dir = options.data_dir;
    so.lease_seconds = options.lease_seconds;
    so.max_task_attempts = options.max_task_attempts;
    so.plan_limits = options.plan_limits;
    so.material_limits = options.material_limits;
    so.max_material_bytes = options.max_material_bytes;
    so.max_plan_bytes = options.max_plan_bytes;
    so.max_workers = options.max_workers;
    so.metrics = &metrics_;
    if (options_.max_watch_streams < 1) {
      return absl::InvalidArgumentError("max_watch_streams: must be at least 1");
    }
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(so);
    if (!store.ok()) return store.status();
    store_ = std::move(*store);
    if (!options_.tokens_file.empty()) {
      absl::StatusOr<std::unique_ptr<TokenTable>> tokens = TokenTable::Load(options_.tokens_file);
      if (!tokens.ok()) return tokens.status();
      tokens_ = std::move(*tokens);
    }
    std::shared_ptr<grpc::ServerCredentials> creds;
    if (!options_.listen_address.empty()) {
      absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> c = MakeServerCredentials(
          options_.listen_address,
          ServerSecurity{options_.tls_cert, options_.tls_key, options_.tls_ca, options_.insecure},
          tokens_.get());
      if (!c.ok()) return c.status();
      creds = std::move(*c);
    }
    jobs_ = std::make_unique<JobServiceImpl>(store_.get(), &stopping_, options_.max_watch_streams,
                                             tokens_.get());
    workers_ = std::make_unique<WorkerServiceImpl>(store_.get());
    brdf_ = std::make_unique<BrdfServiceImpl>(store_.get(), options_, tokens_.get());

    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();
    grpc::ServerBuilder builder;
    int selected_port = 0;
    if (!options_.listen_address.empty()) {
      builder.AddListeningPort(options_.listen_address, creds, &selected_port);
    }
    // gRPC sets SO_REUSEPORT by default: a second coordinator on the same port would silently
    // share the clients with the first instead of failing to start.
    builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    // Issue 27: the synchronous server keeps at most MAX_POLLERS idle threads (default 2); with a
    // thousand workers every call past those started a thread and ended it after (a clone and
    // an munmap per call). Keep enough to serve a burst of calls without creating threads.
    builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MAX_POLLERS, kMaxPollers);
    builder.SetMaxReceiveMessageSize(static_cast<int>(options_.max_message_bytes));
    builder.SetMaxSendMessageSize(static_cast<int>(options_.max_message_bytes));
    builder.RegisterService(jobs_.get());
    builder.RegisterService(workers_.get());
    builder.RegisterService(brdf_.get());
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> hooks;
    hooks.push_back(MakeRpcMetricsInterceptor(&metrics_));
    builder.experimental().SetInterceptorCreators(std::move(hooks));
    server_ = builder.BuildAndStart();
    if (server_ == nullptr || (!options_.listen_address.empty() && selected_port == 0)) {
      server_.reset();
      return absl::UnavailableError(
          absl::StrCat("cannot listen on ", options_.listen_address, " (address in use?)"));
    }
    port_ = selected_port;
    if (grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService()) {
      for (const char* service :
           {"gonio.proto.JobService", "gonio.proto.WorkerService", "gonio.proto.BrdfService"}) {
        health->SetServingStatus(service, true);
      }
    }
    if (!options_.metrics_listen.empty()) {
      // Read-only counts, no data (server/metrics.h): loopback by default, elsewhere on purpose.
      if (!proto::IsLoopbackAddress(options_.metrics_listen) && !options_.insecure &&
          !options_.metrics_any_address) {
        return absl::FailedPreconditionError(absl::StrCat(
            "--metrics-listen ", options_.metrics_listen,
            " is not loopback: the metrics page is plain HTTP without tokens (counts only, no job "
            "ids or data). Listen on 127.0.0.1 and scrape through a proxy, or pass "
            "--metrics-any-address"));
      }
      absl::StatusOr<std::unique_ptr<MetricsHttpServer>> http =
          MetricsHttpServer::Start(options_.metrics_listen, [this] { return MetricsText(); });
      if (!http.ok()) return http.status();
      metrics_http_ = std::move(*http);
    }
    sweeper_ = std::thread([this] { SweepLoop(); });
    return absl::OkStatus();
  }

  int port() const override { return port_; }
  int metrics_port() const override { return metrics_http_ ? metrics_http_->port() : 0; }

  std::string MetricsText() override {
    absl::StatusOr<StoreGauges> gauges = store_->ReadGauges();
    if (!gauges.ok()) {
      spdlog::warn("metrics: cannot read the store's gauges: {}", gauges.status().ToString());
      return metrics_.Render(StoreGauges());
    }
    return metrics_.Render(*gauges);
  }

  absl::Status ReloadTokens() override {
    return tokens_ == nullptr ? absl::OkStatus() : tokens_->Reload();
  }

  bool tokens_required() const override { return tokens_ != nullptr; }

  std::optional<TokenHolder> Authenticate(const std::string& token) override {
    if (tokens_ == nullptr || token.empty()) return std::nullopt;
    const std::optional<Caller> c = tokens_->Find(token);
    if (!c) return std::nullopt;
    return TokenHolder{RoleName(c->role), c->name};
  }

  std::shared_ptr<grpc::Channel> InProcessChannel() override {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(static_cast<int>(options_.max_message_bytes));
    args.SetMaxSendMessageSize(static_cast<int>(options_.max_message_bytes));
    return server_->InProcessChannel(args);
  }

  void Shutdown() override {
    if (shut_down_.exchange(true)) return;
    {
      std::lock_guard lock(sweep_mu_);
      stopping_ = true;
    }
    sweep_cv_.notify_all();
    if (sweeper_.joinable()) sweeper_.join();
    if (metrics_http_ != nullptr) metrics_http_->Stop();
    if (server_ != nullptr) {
      if (grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService()) {
        health->Shutdown();
      }
      // Watch and Download streams notice stopping_ within a poll; the deadline bounds the rest.
      server_->Shutdown(std::chrono::system_clock::now() +
                        std::chrono::milliseconds(std::llround(options_.drain_seconds * 1000)));
    }
    if (store_ != nullptr) store_->Checkpoint();
    {
      std::lock_guard lock(sweep_mu_);
      shut_down_done_ = true;
    }
    sweep_cv_.notify_all();
  }

  void Wait() override {
    std::unique_lock lock(sweep_mu_);
    sweep_cv_.wait(lock, [this] { return shut_down_done_; });
  }

 private:
  void SweepLoop() {
    // A quarter of a lease keeps an expired task waiting at most 25% longer than its lease.
    const double interval = std::clamp(options_.lease_seconds / 4, 0.05, 1.0);
    auto next_retention = std::chrono::steady_clock::now();
    std::unique_lock lock(sweep_mu_);
    while (!stopping_) {
      sweep_cv_.wait_for(lock, std::chrono::duration<double>(interval));
      if (stopping_) break;
      lock.unlock();
      absl::StatusOr<int> n = store_->SweepExpiredLeases();
      if (!n.ok()) {
        spdlog::error("lease sweep: {}", n.status().ToString());
      } else if (*n > 0) {
        spdlog::info("lease sweep: re-queued {} expired task(s)", *n);
      }
      if (options_.retention_days > 0 && std::chrono::steady_clock::now() >= next_retention) {
        // A tenth of the retention between looks, within [1 s, 1 min]: a job outlives its
        // retention by at most that.
        next_retention = std::chrono::steady_clock::now() +
                         std::chrono::milliseconds(std::llround(
                             std::clamp(options_.retention_days * 86400e3 / 10, 1000.0, 60000.0)));
        const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count();
        absl::StatusOr<int> d =
            store_->DeleteFinishedBefore(now_ms - std::llround(options_.retention_days * 86400e3));
        if (!d.ok()) {
          spdlog::error("retention: {}", d.status().ToString());
        } else if (*d > 0) {
          spdlog::info("retention: deleted {} job(s) finished over {} day(s) ago", *d,
                       options_.retention_days);
        }
      }
      lock.lock();
    }
  }

  CoordinatorOptions options_;
  // Declaration order is destruction order reversed: the server goes before the services,
  // the services before the store, the store before the metrics it feeds.
  Metrics metrics_;
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<TokenTable> tokens_;
  std::unique_ptr<JobServiceImpl> jobs_;
  std::unique_ptr<WorkerServiceImpl> workers_;
  std::unique_ptr<BrdfServiceImpl> brdf_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<MetricsHttpServer> metrics_http_;  // stopped before the store goes
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> shut_down_{false};
  std::mutex sweep_mu_;
  std::condition_variable sweep_cv_;
  bool shut_down_done_ = false;  // guarded by sweep_mu_
  std::thread sweeper_;
};

}  // namespace

bool CoordinatorServer::RoleMayCall(const std::string& role, const std::string& path) {
  Role r;
  if (role == "admin") {
    r = Role::kAdmin;
  } else if (role == "client") {
    r = Role::kClient;
  } else if (role == "worker") {
    r = Role::kWorker;
  } else {
    return false;
  }
  return MethodAllowed(path, r);
}

absl::StatusOr<std::unique_ptr<CoordinatorServer>> CoordinatorServer::Start(
    const CoordinatorOptions& options) {
  auto server = std::make_unique<CoordinatorImpl>();
  if (absl::Status s = server->Init(options); !s.ok()) return s;
  return std::unique_ptr<CoordinatorServer>(std::move(server));
}

}  // namespace gonio::server
