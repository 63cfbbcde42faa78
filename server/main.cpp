// gonio-coordinator: the job store, the merge and the three gRPC services (DESIGN.md).
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/synchronization/mutex.h"
#include "gonio/dashboard/dashboard.h"
#include "gonio/server/coordinator.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"

int main(int argc, char** argv) {
  // Issue 27: the Debian build of Abseil checks every absl::Mutex lock (gRPC's, thousands per
  // second at a thousand workers) for lock-order cycles, a few percent of the coordinator's CPU.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  CLI::App app{"gonio-coordinator: runs the gonio job coordinator"};
  gonio::server::CoordinatorOptions options;
  options.listen_address = "localhost:50051";
  app.add_option("--listen", options.listen_address,
                 "address to serve on, HOST:PORT (port 0 picks a free one)")
      ->capture_default_str();
  app.add_option("--data-dir", options.data_dir, "directory of the job store and databases")
      ->required();
  app.add_option("--lease-seconds", options.lease_seconds,
                 "a task lease expires this long after the last heartbeat")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-attempts", options.max_task_attempts,
                 "attempts (failures or expired leases) of a task before its job fails")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--drain-seconds", options.drain_seconds,
                 "on SIGTERM or SIGINT, wait this long for running calls before exiting")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--max-batch", options.max_batch,
                 "directions per BRDF Evaluate/Sample/Pdf call at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 24));
  app.add_option("--query-cache", options.query_cache_entries,
                 "finished jobs whose BRDF databases stay loaded for queries")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 16));
  // Limits (issue 13): what one request may cost the coordinator.
  app.add_option("--max-material-bytes", options.max_material_bytes,
                 "largest material accepted by Submit, serialized, in bytes")
      ->capture_default_str()
      ->check(CLI::Range(size_t(1) << 10, size_t(64) << 20));
  app.add_option("--retention-days", options.retention_days,
                 "delete finished jobs (and their databases) this many days after they end; 0 "
                 "keeps them until `gonio delete`")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e5));
  app.add_option("--max-plan-bytes", options.max_plan_bytes,
                 "largest sampling plan accepted by Submit, serialized, in bytes")
      ->capture_default_str()
      ->check(CLI::Range(size_t(1) << 10, size_t(64) << 20));
  app.add_option("--max-directions", options.plan_limits.max_directions,
                 "incident directions (tasks) per job at most")
      ->capture_default_str()
      ->check(CLI::Range(int64_t(1), int64_t(gonio::proto::kMaxDirections)));
  app.add_option("--max-rays", options.plan_limits.max_rays, "rays per incident direction at most")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t(1), gonio::proto::kMaxRays));
  app.add_option("--max-layers", options.material_limits.max_layers, "layers per material at most")
      ->capture_default_str()
      ->check(CLI::Range(1, gonio::proto::kMaxLayers));
  app.add_option("--max-inclusions", options.material_limits.max_inclusions_per_tile,
                 "pigment spheres or platelets per layer and tile at most")
      ->capture_default_str()
      ->check(CLI::Range(int64_t(1), gonio::proto::kMaxInclusionsPerTile));
  app.add_option("--max-watch-streams", options.max_watch_streams,
                 "Watch streams open at once at most (each holds a thread)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--max-workers", options.max_workers, "registered workers (seen lately) at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  app.add_option("--max-message-bytes", options.max_message_bytes,
                 "largest gRPC message sent or received, in bytes")
      ->capture_default_str()
      ->check(CLI::Range(size_t(1) << 20, size_t(1) << 30));
  // Security (issue 13): README "TLS and tokens".
  app.add_option("--tls-cert", options.tls_cert, "PEM certificate chain: serve TLS")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", options.tls_key, "PEM private key of --tls-cert")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-ca", options.tls_ca,
                 "PEM CA: require client certificates signed by it (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tokens", options.tokens_file,
                 "bearer tokens, lines `TOKEN ROLE NAME` (roles client, worker, admin); re-read "
                 "when it changes and on SIGHUP")
      ->check(CLI::ExistingFile);
  app.add_flag("--insecure", options.insecure,
               "allow a non-loopback --listen, --metrics-listen or --http-listen address "
               "without TLS and tokens");
  app.add_option("--metrics-listen", options.metrics_listen,
                 "serve Prometheus metrics at http://ADDR/metrics (HOST:PORT, port 0 picks one; "
                 "off by default; plain HTTP, so loopback unless --metrics-any-address)")
      ->type_name("ADDR");
  app.add_flag("--metrics-any-address", options.metrics_any_address,
               "let --metrics-listen be a non-loopback address (the page holds counts only, no "
               "job ids or data) while gRPC keeps TLS and tokens");
  // The web dashboard (issue 15; README "Web dashboard").
  gonio::dashboard::DashboardOptions dashboard;
  app.add_option("--http-listen", dashboard.listen_address,
                 "serve the web dashboard on HOST:PORT (port 0 picks one, printed at start; HTTPS "
                 "with --tls-cert); off by default");
  app.add_option("--http-host", dashboard.allowed_hosts,
                 "a host name the dashboard is reached by (repeatable); requests naming another "
                 "Host are refused. Loopback names and the --http-listen host are always allowed")
      ->type_name("NAME");
  app.add_option("--http-max-connections", dashboard.max_connections,
                 "dashboard connections open at most; at the limit the longest-waiting one whose "
                 "request has not arrived is closed")
      ->capture_default_str()
      ->check(CLI::Range(4, 100000));
  app.add_option("--http-header-seconds", dashboard.header_seconds,
                 "seconds a dashboard request may take to arrive whole (slow clients are closed)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 3600.0));
  app.add_option("--http-max-grid", dashboard.max_grid_points,
                 "directions per dashboard grid request at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.set_version_flag("--version", std::string("gonio-coordinator ") + GONIO_VERSION);
  CLI11_PARSE(app, argc, argv);

  // Logs go to stderr; stdout carries the one machine-readable "listening on" line.
  spdlog::set_default_logger(spdlog::stderr_color_mt("coordinator"));

  // Block the stop signals in every thread (gRPC's inherit the mask) and take them in main.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGHUP);  // re-read --tokens
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  absl::StatusOr<std::unique_ptr<gonio::server::CoordinatorServer>> server =
      gonio::server::CoordinatorServer::Start(options);
  if (!server.ok()) {
    spdlog::error("{}", server.status().ToString());
    return 1;
  }
  std::unique_ptr<gonio::dashboard::Dashboard> web;
  if (!dashboard.listen_address.empty()) {
    dashboard.tls_cert = options.tls_cert;
    dashboard.tls_key = options.tls_key;
    dashboard.insecure = options.insecure;
    absl::StatusOr<std::unique_ptr<gonio::dashboard::Dashboard>> d =
        gonio::dashboard::Dashboard::Start(dashboard, server->get());
    if (!d.ok()) {
      spdlog::error("{}", d.status().ToString());
      return 1;
    }
    web = std::move(*d);
    const std::string& a = dashboard.listen_address;
    std::cout << "dashboard on " << a.substr(0, a.rfind(':')) << ":" << web->port() << std::endl;
  }
  if (!options.listen_address.empty()) {
    const std::string& a = options.listen_address;
    const size_t colon = a.rfind(':');
    const std::string host = colon == std::string::npos ? a : a.substr(0, colon);
    const std::string actual = host + ":" + std::to_string((*server)->port());
    spdlog::info("gonio-coordinator {} serving, data in {}", GONIO_VERSION, options.data_dir);
    std::cout << "listening on " << actual << std::endl;
  }
  if (!options.metrics_listen.empty()) {
    const std::string& a = options.metrics_listen;
    const std::string host = a.substr(0, a.rfind(':'));
    std::cout << "metrics on " << host << ":" << (*server)->metrics_port() << std::endl;
  }

  int sig = 0;
  while (sigwait(&stop_signals, &sig) == 0 && sig == SIGHUP) {
    if (absl::Status s = (*server)->ReloadTokens(); !s.ok()) {
      spdlog::error("SIGHUP: {} (keeping the previous tokens)", std::string(s.message()));
    } else {
      spdlog::info("SIGHUP: tokens re-read");
    }
  }
  // SIGTERM (systemd stop, Kubernetes, scancel): stop accepting calls, let running ones finish,
  // checkpoint the store. Every store change is one SQLite transaction, so whatever was cut off
  // is either wholly there or not; leases handed out survive (see server/job_store.h) and
  // unfinished jobs resume on the next start.
  spdlog::info("signal {} ({}): draining for up to {} s", sig, strsignal(sig),
               options.drain_seconds);
  if (web != nullptr) web->Stop();
  (*server)->Shutdown();
  web.reset();
  server->reset();
  spdlog::info("stopped cleanly");
  return 0;
}
