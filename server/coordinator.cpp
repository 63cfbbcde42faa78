// The gRPC edge of the coordinator: three services that translate between protos, JobStore calls
// and grpc::Status, plus health, reflection and the lease sweeper.
#include "gonio/server/coordinator.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <list>
#include <mutex>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "job_store.h"
#include "spdlog/spdlog.h"

namespace gonio::server {
namespace {

constexpr uint32_t kDefaultChunkBytes = 1 << 20;
// Download chunks are clamped to this range: tiny chunks would make a client cost the server a
// message per byte, huge ones would exceed clients' default 4 MiB receive limit.
constexpr uint32_t kMinChunkBytes = 1 << 10;
constexpr uint32_t kMaxChunkBytes = 4 << 20;
constexpr int kMaxEvaluatePairs = 1 << 16;
constexpr size_t kEvaluateCacheEntries = 4;
constexpr double kWatchPollSeconds = 0.2;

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

class JobServiceImpl final : public proto::JobService::Service {
 public:
  JobServiceImpl(JobStore* store, const std::atomic<bool>* stopping)
      : store_(store), stopping_(stopping) {}

  grpc::Status Submit(grpc::ServerContext*, const proto::SubmitRequest* req,
                      proto::SubmitResponse* resp) override {
    absl::StatusOr<std::string> id = store_->SubmitJob(req->material(), req->plan());
    if (!id.ok()) return ToGrpc(id.status());
    resp->set_job_id(*id);
    return grpc::Status::OK;
  }

  grpc::Status Get(grpc::ServerContext*, const proto::GetJobRequest* req,
                   proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    absl::StatusOr<proto::JobStatus> st = store_->GetJob(req->job_id());
    if (!st.ok()) return ToGrpc(st.status());
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status List(grpc::ServerContext*, const proto::ListJobsRequest*,
                    proto::ListJobsResponse* resp) override {
    absl::StatusOr<std::vector<proto::JobStatus>> jobs = store_->ListJobs();
    if (!jobs.ok()) return ToGrpc(jobs.status());
    for (proto::JobStatus& j : *jobs) *resp->add_jobs() = std::move(j);
    return grpc::Status::OK;
  }

  grpc::Status Watch(grpc::ServerContext* ctx, const proto::WatchJobRequest* req,
                     grpc::ServerWriter<proto::JobStatus>* writer) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    std::string last_key;
    for (;;) {
      // Read the counter before the status, so a change in between wakes the wait at once.
      const uint64_t seen = store_->ChangeCount();
      absl::StatusOr<proto::JobStatus> st = store_->GetJob(req->job_id());
      if (!st.ok()) return ToGrpc(st.status());
      const std::string key = WatchKey(*st);
      if (key != last_key) {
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

  grpc::Status Cancel(grpc::ServerContext*, const proto::CancelJobRequest* req,
                      proto::JobStatus* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    absl::StatusOr<proto::JobStatus> st = store_->CancelJob(req->job_id());
    if (!st.ok()) return ToGrpc(st.status());
    *resp = std::move(*st);
    return grpc::Status::OK;
  }

  grpc::Status ListWorkers(grpc::ServerContext*, const proto::ListWorkersRequest*,
                           proto::ListWorkersResponse* resp) override {
    absl::StatusOr<std::vector<proto::WorkerInfo>> workers = store_->ListWorkers();
    if (!workers.ok()) return ToGrpc(workers.status());
    for (proto::WorkerInfo& w : *workers) *resp->add_workers() = std::move(w);
    return grpc::Status::OK;
  }

 private:
  JobStore* store_;
  const std::atomic<bool>* stopping_;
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
    absl::StatusOr<bool> accepted =
        store_->CompleteTask(req->worker_id(), req->lease_id(), req->tree());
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

// Databases read for Evaluate, kept for the next call: renderers ask about the same job often.
class DatabaseCache {
 public:
  absl::StatusOr<std::shared_ptr<const storage::BrdfDatabase>> Get(const std::string& job_id,
                                                                   const std::string& path) {
    {
      std::lock_guard lock(mu_);
      for (auto it = entries_.begin(); it != entries_.end(); ++it) {
        if (it->first == job_id) {
          entries_.splice(entries_.begin(), entries_, it);
          return entries_.front().second;
        }
      }
    }
    absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
    if (!db.ok()) return db.status();
    auto shared = std::make_shared<const storage::BrdfDatabase>(std::move(*db));
    std::lock_guard lock(mu_);
    entries_.emplace_front(job_id, shared);
    if (entries_.size() > kEvaluateCacheEntries) entries_.pop_back();
    return shared;
  }

 private:
  std::mutex mu_;
  std::list<std::pair<std::string, std::shared_ptr<const storage::BrdfDatabase>>> entries_;
};

grpc::Status CheckDirection(const proto::Direction& d, const std::string& field) {
  if (!std::isfinite(d.theta_deg()) || d.theta_deg() < 0 || d.theta_deg() > 180) {
    return Invalid(absl::StrCat(field, ".theta_deg: must be in [0, 180], got ", d.theta_deg()));
  }
  if (!std::isfinite(d.phi_deg())) return Invalid(absl::StrCat(field, ".phi_deg: must be finite"));
  return grpc::Status::OK;
}

class BrdfServiceImpl final : public proto::BrdfService::Service {
 public:
  BrdfServiceImpl(JobStore* store, size_t max_message_bytes)
      : store_(store), max_message_bytes_(max_message_bytes) {}

  grpc::Status Describe(grpc::ServerContext*, const proto::DescribeRequest* req,
                        proto::DescribeResponse* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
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
    absl::StatusOr<JobArtifact> a = store_->GetArtifact(req->job_id());
    if (!a.ok()) return ToGrpc(a.status());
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

  grpc::Status Evaluate(grpc::ServerContext*, const proto::EvaluateRequest* req,
                        proto::EvaluateResponse* resp) override {
    if (grpc::Status s = RequireId(req->job_id(), "job_id"); !s.ok()) return s;
    if (req->incoming_size() != req->outgoing_size()) {
      return Invalid(absl::StrCat("outgoing: ", req->outgoing_size(), " directions for ",
                                  req->incoming_size(), " incoming ones; they pair up"));
    }
    if (req->incoming_size() > kMaxEvaluatePairs) {
      return Invalid(absl::StrCat("incoming: at most ", kMaxEvaluatePairs, " pairs per call, got ",
                                  req->incoming_size()));
    }
    for (int i = 0; i < req->incoming_size(); ++i) {
      if (grpc::Status s = CheckDirection(req->incoming(i), absl::StrCat("incoming[", i, "]"));
          !s.ok()) {
        return s;
      }
      if (grpc::Status s = CheckDirection(req->outgoing(i), absl::StrCat("outgoing[", i, "]"));
          !s.ok()) {
        return s;
      }
    }
    absl::StatusOr<JobArtifact> a = store_->GetArtifact(req->job_id());
    if (!a.ok()) return ToGrpc(a.status());
    absl::StatusOr<std::shared_ptr<const storage::BrdfDatabase>> db =
        cache_.Get(req->job_id(), a->path);
    if (!db.ok()) return ToGrpc(db.status());
    const proto::BrdfSphere& sphere = (*db)->sphere;
    // The reply must fit in a message: 8 bytes a value plus framing.
    const size_t reply_bytes = size_t(req->incoming_size()) * (sphere.wavelength_nm_size() * 8 + 8);
    if (reply_bytes > max_message_bytes_ / 2) {
      return Invalid(absl::StrCat("incoming: ", req->incoming_size(),
                                  " pairs make a reply too big; send fewer per call"));
    }
    *resp->mutable_wavelength_nm() = sphere.wavelength_nm();
    for (int i = 0; i < req->incoming_size(); ++i) {
      absl::StatusOr<std::vector<double>> v =
          storage::EvaluateBrdf(sphere, req->incoming(i), req->outgoing(i));
      if (!v.ok()) {
        return grpc::Status(static_cast<grpc::StatusCode>(v.status().code()),
                            absl::StrCat("pair ", i, ": ", std::string(v.status().message())));
      }
      proto::Spectrum1* out = resp->add_value();
      out->mutable_value()->Add(v->begin(), v->end());
    }
    return grpc::Status::OK;
  }

 private:
  JobStore* store_;
  size_t max_message_bytes_;
  DatabaseCache cache_;
};

class CoordinatorImpl final : public CoordinatorServer {
 public:
  ~CoordinatorImpl() override { Shutdown(); }

  absl::Status Init(const CoordinatorOptions& options) {
    options_ = options;
    if (options_.max_message_bytes < (1u << 20) || options_.max_message_bytes > (1u << 30)) {
      return absl::InvalidArgumentError("max_message_bytes: must be in [1 MiB, 1 GiB]");
    }
    JobStoreOptions so;
    so.data_dir = options.data_dir;
    so.lease_seconds = options.lease_seconds;
    so.max_task_attempts = options.max_task_attempts;
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(so);
    if (!store.ok()) return store.status();
    store_ = std::move(*store);
    jobs_ = std::make_unique<JobServiceImpl>(store_.get(), &stopping_);
    workers_ = std::make_unique<WorkerServiceImpl>(store_.get());
    brdf_ = std::make_unique<BrdfServiceImpl>(store_.get(), options_.max_message_bytes);

    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();
    grpc::ServerBuilder builder;
    int selected_port = 0;
    if (!options_.listen_address.empty()) {
      builder.AddListeningPort(options_.listen_address, grpc::InsecureServerCredentials(),
                               &selected_port);
    }
    // gRPC sets SO_REUSEPORT by default: a second coordinator on the same port would silently
    // share the clients with the first instead of failing to start.
    builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    builder.SetMaxReceiveMessageSize(static_cast<int>(options_.max_message_bytes));
    builder.SetMaxSendMessageSize(static_cast<int>(options_.max_message_bytes));
    builder.RegisterService(jobs_.get());
    builder.RegisterService(workers_.get());
    builder.RegisterService(brdf_.get());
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
    sweeper_ = std::thread([this] { SweepLoop(); });
    return absl::OkStatus();
  }

  int port() const override { return port_; }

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
      lock.lock();
    }
  }

  CoordinatorOptions options_;
  // Declaration order is destruction order reversed: the server goes before the services,
  // the services before the store.
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<JobServiceImpl> jobs_;
  std::unique_ptr<WorkerServiceImpl> workers_;
  std::unique_ptr<BrdfServiceImpl> brdf_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> shut_down_{false};
  std::mutex sweep_mu_;
  std::condition_variable sweep_cv_;
  bool shut_down_done_ = false;  // guarded by sweep_mu_
  std::thread sweeper_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<CoordinatorServer>> CoordinatorServer::Start(
    const CoordinatorOptions& options) {
  auto server = std::make_unique<CoordinatorImpl>();
  if (absl::Status s = server->Init(options); !s.ok()) return s;
  return std::unique_ptr<CoordinatorServer>(std::move(server));
}

}  // namespace gonio::server
