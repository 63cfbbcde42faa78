// The coordinator: job store, planning, leases, merging, and the three gRPC services.
#ifndef GONIO_SERVER_COORDINATOR_H_
#define GONIO_SERVER_COORDINATOR_H_

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "grpcpp/channel.h"

namespace gonio::server {

struct CoordinatorOptions {
  std::string data_dir;         // jobs.sqlite and one BRDF database per finished job
  std::string listen_address;   // e.g. "127.0.0.1:50051"; empty: in-process channels only
  double lease_seconds = 30.0;  // a task lease expires this long after the last heartbeat
  int max_task_attempts = 3;    // failures (or expiries) before the job fails
  size_t max_message_bytes = 64 << 20;
  double drain_seconds = 5.0;      // Shutdown waits this long for running calls, then cancels them
  int max_batch = 1 << 16;         // directions per BrdfService Evaluate/Sample/Pdf call
  size_t query_cache_entries = 8;  // finished jobs' BRDF queries kept loaded
  // Limits (issue 13), each a gonio-coordinator flag: what one request may cost.
  proto::PlanLimits plan_limits;          // directions per job (checked in 64 bits), rays
  proto::MaterialLimits material_limits;  // layers, inclusions per layer and tile
  size_t max_material_bytes = 1 << 20;    // a submitted material, serialized
  size_t max_plan_bytes = 256 << 10;      // a submitted sampling plan, serialized (issue 27)
  int max_workers = 10000;                // registered workers seen lately
  int max_watch_streams = 1000;           // Watch streams open at once (each holds a thread)
  // Retention (issue 27): finished jobs last updated longer ago than this are deleted, with their
  // databases (checked every tenth of that, 1 s to 1 min); 0 keeps them until `gonio delete`.
  double retention_days = 0;
  // Security (issue 13; server/auth.h has the rules): TLS certificate chain and key (PEM files),
  // the CA that client certificates must be signed by (mutual TLS), the tokens file, and whether
  // a non-loopback listen address may go without TLS and tokens. Empty: plaintext, no checks.
  std::string tls_cert, tls_key, tls_ca, tokens_file;
  bool insecure = false;
  // Prometheus text format at http://ADDR/metrics (issue 13; server/metrics.h lists what); empty:
  // off. The page is read-only counts with no job ids, names or data, served without TLS or
  // tokens; a non-loopback address still needs `insecure`, so it is never exposed by accident.
  std::string metrics_listen;
  // Serve metrics_listen on a non-loopback address without `insecure` (issue 27: a Kubernetes
  // HPA and Prometheus scrape the pod's address, while gRPC keeps TLS and tokens).
  bool metrics_any_address = false;
};

// A running coordinator. Thread-safe. Destruction shuts the server down.
//
// Serves gonio.proto.JobService, WorkerService and BrdfService (proto/gonio/service.proto), plus
// grpc.health.v1 (SERVING for "" and each service) and server reflection. Store errors map to the
// gRPC code of the same name with the same message (bad input: INVALID_ARGUMENT naming the
// field). Download chunks default to 1 MiB and are clamped to [1 KiB, 4 MiB]. Evaluate, Sample
// and Pdf take at most max_batch directions per call and answer from a storage::BrdfQuery loaded
// once per finished job (the last query_cache_entries jobs asked about stay loaded); an incoming
// direction outside the job's sampled theta range is INVALID_ARGUMENT naming the field
// (`incoming[3].theta_deg: ...`), an unknown job NOT_FOUND naming the id, and a database file
// that no longer reads, or whose bytes no longer match the sha256 recorded when it was written,
// DATA_LOSS (checked when a job's database is opened for Evaluate, Sample, Pdf or Download).
// Watch streams beyond max_watch_streams are RESOURCE_EXHAUSTED. Unfinished jobs resume on
// Start; tasks leased before a restart keep their lease, extended by the downtime (see
// server/job_store.h). One coordinator per data_dir (flock).
// With tokens_file, every call over the network needs a token whose role allows the method
// (UNAUTHENTICATED / PERMISSION_DENIED); a job records its submitter, and a client role cancels
// only its own jobs. InProcessChannel calls skip the token check; with tokens they cannot submit
// or cancel.
// Ownership (issue 27): a client sees (Get, List, Watch, Detail, GetJobLogs, and BrdfService's
// Describe, Download, Evaluate, Sample, Pdf, Albedo) its own jobs and those of the names sharing
// a group with it in the tokens file, and changes (Cancel, SetPriority, Retry) its own only; an
// admin acts on any job. Another's job is PERMISSION_DENIED naming the caller, the job and its
// owner; List leaves it out.
class CoordinatorServer {
 public:
  // Opens (or creates) the job store in data_dir, resumes unfinished jobs, starts serving.
  static absl::StatusOr<std::unique_ptr<CoordinatorServer>> Start(
      const CoordinatorOptions& options);
  virtual ~CoordinatorServer() = default;

  // The port actually bound (useful with port 0), or 0 when not listening.
  virtual int port() const = 0;
  // The port the metrics page is served on, or 0 without metrics_listen.
  virtual int metrics_port() const = 0;
  // The metrics page as /metrics serves it (Prometheus text format 0.0.4).
  virtual std::string MetricsText() = 0;
  // A channel to this server that does not touch the network.
  virtual std::shared_ptr<grpc::Channel> InProcessChannel() = 0;
  // Stops accepting calls (health turns NOT_SERVING), waits up to drain_seconds for running ones,
  // and checkpoints the job store so its file is complete on its own.
  virtual void Shutdown() = 0;
  // Blocks until Shutdown.
  virtual void Wait() = 0;
  // Reads the tokens file again now (it is also re-read when it changes); the previous tokens
  // stay on error. OK without a tokens file.
  virtual absl::Status ReloadTokens() = 0;

  // For front ends served beside gRPC (the dashboard, server/dashboard/), which call the services
  // through InProcessChannel with the caller's token in `authorization` metadata: the same token
  // check that network calls get (server/auth.h), done by the front end before it calls.
  struct TokenHolder {
    std::string role;  // client, worker or admin
    std::string name;
  };
  // Whether calls need a token (--tokens given).
  virtual bool tokens_required() const = 0;
  // The holder of `token`; nullopt for an unknown one (or without --tokens).
  virtual std::optional<TokenHolder> Authenticate(const std::string& token) = 0;
  // Whether `role` may call the gRPC method `path` ("/gonio.proto.JobService/Cancel").
  static bool RoleMayCall(const std::string& role, const std::string& path);
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_COORDINATOR_H_
