// The coordinator's web dashboard (issue 15): HTML pages, a three.js lobe viewer and a small JSON
// API, served over HTTP(S) by cpp-httplib beside the gRPC services.
//
// The API mirrors the gRPC services and calls them through the coordinator's InProcessChannel,
// so every answer, error code and message is the service's own. The token check is the gRPC one
// (CoordinatorServer::Authenticate and RoleMayCall), done here before each call: an
// `Authorization: Bearer TOKEN` header, or the `gonio_token` cookie set by the login form
// (POST /login). Without a valid token an API call is 401 JSON and a page is the login page.
//
//   GET  /api/whoami                        {name, role, tokens_required, csrf}
//   GET  /api/jobs[?limit=N&page_token=T&order=newest|oldest]
//                                           JobService.List        (ListJobsResponse, one page)
//   GET  /api/jobs/ID                       JobService.Detail      (JobDetail)
//   POST /api/jobs/ID/cancel                JobService.Cancel      (JobStatus)
//   POST /api/jobs/ID/retry                 JobService.Retry       (JobStatus)
//   POST /api/jobs/ID/delete                JobService.Delete      (DeleteJobResponse)
//   GET  /api/workers                       JobService.ListWorkers (ListWorkersResponse)
//   GET  /api/jobs/ID/describe              BrdfService.Describe   (DescribeResponse)
//   GET  /api/jobs/ID/albedo?theta=T&phi=P  BrdfService.Albedo     (AlbedoResponse)
//   POST /api/jobs/ID/evaluate              BrdfService.Evaluate, body an EvaluateRequest in
//                                           protobuf JSON (job_id from the path)
//   GET  /api/jobs/ID/grid?theta_i=T&phi_i=P&n_theta=N&n_phi=M[&side=reflect|transmit]
//        BrdfService.Evaluate on an N x M grid of outgoing directions (theta at cell centres of
//        [0, 90] or [90, 180], phi at k * 360 / M): {wavelength_nm, theta_deg, phi_deg,
//        value: [[per bin] per point, phi fastest], rgb: [[r, g, b] per point]}, the colour being
//        the spectrum's sRGB chromaticity (client/colour, D65) at full brightness.
//
// Cross-site requests (issue 27): every request's Host must be the dashboard's; a POST from a
// browser page of another origin (Sec-Fetch-Site other than same-origin, or a foreign Origin) is
// 403, and a POST authenticated by the cookie (or made without --tokens) must carry the header
// X-Gonio-Csrf with the `csrf` that /api/whoami gives that session. Calls with an Authorization
// header need no CSRF token.
//
// Responses are protobuf JSON with the proto field names (64-bit integers as strings). Errors are
// {"code": "NOT_FOUND", "code_number": 5, "message": "..."} with an HTTP status of the same sense
// (400, 401, 403, 404, 409, 413, 429, 500, 503).
#ifndef GONIO_DASHBOARD_DASHBOARD_H_
#define GONIO_DASHBOARD_DASHBOARD_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/server/coordinator.h"

namespace gonio::dashboard {

struct DashboardOptions {
  std::string listen_address;     // HOST:PORT, port 0 picks a free one
  std::string tls_cert, tls_key;  // PEM files: serve HTTPS (the coordinator's --tls-cert/--tls-key)
  bool insecure = false;          // allow a non-loopback address without TLS
  int max_grid_points = 32768;    // n_theta * n_phi of a grid request at most
  size_t max_body_bytes = 1 << 20;
  int threads = 64;  // request threads: each runs one request once it has arrived whole
  // Slow clients (issue 27; server/include/gonio/server/http_guard.h): connections open at most
  // (at the limit the longest-waiting unarrived request is closed), and the seconds a request
  // may take to arrive (--http-max-connections, --http-header-seconds).
  int max_connections = 256;
  double header_seconds = 10;
  // Host names (or addresses) the dashboard answers to besides its listen address and, on
  // loopback, localhost: the coordinator's --http-host (issue 27). A request with another Host
  // header is refused (DNS rebinding); on a wildcard address without names any Host is answered.
  std::vector<std::string> allowed_hosts;
};

class Dashboard {
 public:
  // Binds and starts serving in a thread of its own. INVALID_ARGUMENT for a bad address or
  // option; FAILED_PRECONDITION for a non-loopback address without TLS (tokens would travel in
  // clear) unless insecure; UNAVAILABLE when the address cannot be bound. `coordinator` must
  // outlive the dashboard.
  static absl::StatusOr<std::unique_ptr<Dashboard>> Start(const DashboardOptions& options,
                                                          server::CoordinatorServer* coordinator);
  virtual ~Dashboard() = default;
  virtual int port() const = 0;
  // Stops serving and joins the thread (also done on destruction).
  virtual void Stop() = 0;
};

}  // namespace gonio::dashboard

#endif  // GONIO_DASHBOARD_DASHBOARD_H_
