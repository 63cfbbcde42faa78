#include "metrics_http.h"

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "gonio/server/http_guard.h"
#include "httplib.h"
#include "spdlog/spdlog.h"

namespace gonio::server {
namespace {

class HttplibMetricsServer final : public MetricsHttpServer {
 public:
  ~HttplibMetricsServer() override { Stop(); }

  absl::Status Init(const std::string& address, std::function<std::string()> render) {
    const size_t colon = address.rfind(':');
    int port = -1;
    if (colon == std::string::npos ||
        !absl::SimpleAtoi(absl::string_view(address).substr(colon + 1), &port) || port < 0 ||
        port > 65535) {
      return absl::InvalidArgumentError(
          absl::StrCat("--metrics-listen ", address, ": expected HOST:PORT"));
    }
    std::string host = address.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
      host = host.substr(1, host.size() - 2);
    }
    if (host.empty()) host = "0.0.0.0";
    // Slow clients wait outside the request threads (issue 27: 20 connections trickling headers
    // stalled /metrics); a scrape is small and quick.
    HttpGuardOptions guard;
    guard.threads = 4;
    guard.max_connections = 64;
    guard.header_seconds = 10;
    guard.request_seconds = 30;
    guard_ = HttpGuard::Install(&server_, guard, /*tls=*/false);
    server_.set_read_timeout(5);
    server_.set_write_timeout(10);
    server_.set_pre_routing_handler([this](const httplib::Request&, httplib::Response&) {
      guard_->RequestRead();
      return httplib::Server::HandlerResponse::Unhandled;
    });
    server_.Get("/metrics",
                [render = std::move(render)](const httplib::Request&, httplib::Response& res) {
                  res.set_content(render(), "text/plain; version=0.0.4; charset=utf-8");
                });
    server_.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("gonio-coordinator: metrics at /metrics\n", "text/plain");
    });
    if (port == 0) {
      port = server_.bind_to_any_port(host);
    } else if (!server_.bind_to_port(host, port)) {
      port = -1;
    }
    if (port <= 0) {
      return absl::UnavailableError(
          absl::StrCat("--metrics-listen ", address, ": cannot listen (address in use?)"));
    }
    port_ = port;
    guard_->set_port(port);
    thread_ = std::thread([this] {
      if (!server_.listen_after_bind()) spdlog::error("metrics server stopped with an error");
      listen_returned_ = true;
    });
    return absl::OkStatus();
  }

  int port() const override { return port_; }

  void Stop() override {
    if (stopped_.exchange(true)) return;
    // httplib's stop() does nothing until listen_after_bind has started its loop; wait for that
    // (it exits at once when it cannot run).
    for (int i = 0; i < 5000 && !server_.is_running() && thread_.joinable(); ++i) {
      if (listen_returned_.load()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    server_.stop();
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::shared_ptr<HttpGuard> guard_;  // outlives server_'s listen loop (Stop joins it)
  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<bool> stopped_{false};
  std::atomic<bool> listen_returned_{false};
};

}  // namespace

absl::StatusOr<std::unique_ptr<MetricsHttpServer>> MetricsHttpServer::Start(
    const std::string& address, std::function<std::string()> render) {
  auto server = std::make_unique<HttplibMetricsServer>();
  if (absl::Status s = server->Init(address, std::move(render)); !s.ok()) return s;
  return std::unique_ptr<MetricsHttpServer>(std::move(server));
}

}  // namespace gonio::server
