// The HTTP side of the metrics page (issue 13): GET /metrics over cpp-httplib (Debian's
// libcpp-httplib-dev), serving whatever `render` returns, as text/plain; version=0.0.4. Kept apart
// from the rest of the coordinator so other HTTP endpoints (a dashboard) can live beside it.
// Private to gonio_server.
#ifndef GONIO_SERVER_METRICS_HTTP_H_
#define GONIO_SERVER_METRICS_HTTP_H_

#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace gonio::server {

class MetricsHttpServer {
 public:
  // Listens on `address` (HOST:PORT, port 0 picks a free one; [::1]:PORT for IPv6) and serves
  // until destruction. UNAVAILABLE when it cannot listen, INVALID_ARGUMENT for a malformed address.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(
      const std::string& address, std::function<std::string()> render);
  virtual ~MetricsHttpServer() = default;
  virtual int port() const = 0;
  // Stops listening and joins the server thread (also done by the destructor).
  virtual void Stop() = 0;
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_METRICS_HTTP_H_
