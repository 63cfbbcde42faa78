// gonio-worker: leases tasks from a coordinator, traces them and returns their capture trees.
#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <string>

#include "CLI/CLI.hpp"
#include "gonio/proto/channel.h"
#include "gonio/worker/worker_loop.h"
#include "grpcpp/grpcpp.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop.store(true); }  // lock-free: async-signal-safe
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gonio-worker: traces tasks leased from a gonio coordinator"};
  const char* env = std::getenv("GONIO_COORDINATOR");
  std::string coordinator = env != nullptr && *env != '\0' ? env : "localhost:50051";
  gonio::worker::WorkerOptions options;
  app.add_option("--coordinator", coordinator,
                 "coordinator address (default: $GONIO_COORDINATOR, then localhost:50051)")
      ->capture_default_str();
  app.add_option("--threads", options.threads, "tracing threads (0: all hardware threads)")
      ->capture_default_str()
      ->check(CLI::Range(0, 4096));
  app.add_option("--name", options.name, "name shown by `gonio workers` (default: host-pid)");
  app.add_option("--exit-when-idle", options.exit_when_idle_seconds,
                 "exit 0 once the coordinator has had no task for this many seconds (0: never)")
      ->check(CLI::Range(0.0, 1e7));
  // A coordinator with TLS and tokens (issue 13; README "TLS and tokens").
  gonio::proto::ChannelSecurity security;
  app.add_flag("--tls", security.tls, "connect with TLS, trusting the system roots");
  app.add_option("--tls-ca", security.tls_ca, "PEM CA of the coordinator's certificate (TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-cert", security.tls_cert, "PEM client certificate (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", security.tls_key, "PEM key of --tls-cert")->check(CLI::ExistingFile);
  app.add_option("--tls-server-name", security.tls_server_name,
                 "name the coordinator's certificate must carry (default: the address's host)");
  app.add_option("--token-file", security.token_file,
                 "file holding this worker's token (default: $GONIO_TOKEN)")
      ->check(CLI::ExistingFile);
  app.set_version_flag("--version", std::string("gonio-worker ") + GONIO_VERSION);
  CLI11_PARSE(app, argc, argv);

  spdlog::set_default_logger(spdlog::stderr_color_mt("worker"));
  struct sigaction sa = {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  // Notice a restarted coordinator within a second, not after gRPC's default two minutes
  // (issue 27: lease again within 2 s of its return; worker_loop.cpp backs off 0.5 s at most).
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 1000);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 500);
  // A lost connection re-resolves the address first, which gRPC limits to once per 30 s by
  // default; that, not the backoff, kept workers away for seconds after the coordinator's return.
  args.SetInt(GRPC_ARG_DNS_MIN_TIME_BETWEEN_RESOLUTIONS_MS, 200);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> made =
      gonio::proto::MakeCoordinatorChannel(coordinator, security, args);
  if (!made.ok()) {
    spdlog::error("{}", std::string(made.status().message()));
    return 2;
  }
  std::shared_ptr<grpc::Channel> channel = std::move(*made);
  spdlog::info("gonio-worker {} using coordinator {}", GONIO_VERSION, coordinator);
  absl::Status s = gonio::worker::RunWorker(channel, options, g_stop);
  if (!s.ok()) {
    spdlog::error("{}", s.ToString());
    return 1;
  }
  return 0;
}
