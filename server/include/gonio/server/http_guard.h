// Slow-client protection for the coordinator's cpp-httplib servers, the dashboard and /metrics
// (issue 27: 300 connections sending a header line every 2 s stalled the dashboard, 20 did the
// same to /metrics). cpp-httplib gives each connection a pool thread from its first byte and
// times out each read, not the request, so a client trickling bytes holds a thread for ever.
//
// HttpGuard is the server's task queue. A new connection first waits in one poller thread, not
// in the pool, until its request has arrived: for plain HTTP its whole header (and a body of up
// to 64 KiB) must be in the socket buffer, for TLS its first bytes. A connection that has not
// got there within `header_seconds` is closed, whatever it sends meanwhile, and so is one whose
// request then runs past `request_seconds` in the pool (a TLS client that trickles, a body that
// stalls). At `max_connections` open the longest-waiting connection whose request has not
// arrived is closed to make room (a prompt client is never that one); only when all are running
// is the new one closed, as is one over `max_per_peer` from one address (0: no such limit).
// Keep-alive is turned off, so each request is staged this way, and the listen backlog is raised
// from cpp-httplib's 5 to SOMAXCONN (set_port), so a burst of connections is not dropped.
//
// Thread-safe; owns a poller and a watchdog thread. The server must be stopped (its listen loop
// returned) before the guard is destroyed.
#ifndef GONIO_SERVER_HTTP_GUARD_H_
#define GONIO_SERVER_HTTP_GUARD_H_

#include <memory>

#include "httplib.h"

namespace gonio::server {

struct HttpGuardOptions {
  int threads = 16;             // pool threads that run requests
  int max_connections = 256;    // open connections (waiting or running) at most
  int max_per_peer = 0;         // from one IP address at most; 0: no limit
  double header_seconds = 10;   // a request must have arrived within this
  double request_seconds = 90;  // and have been answered within this (from its arrival)
};

class HttpGuard {
 public:
  // Installs itself on `server` (its task queue, keep-alive off, the request phase hook). The
  // guard must outlive the server's listen loop. `port` is set later with set_port, once bound.
  static std::shared_ptr<HttpGuard> Install(httplib::Server* server,
                                            const HttpGuardOptions& options, bool tls);
  virtual ~HttpGuard() = default;
  // The port the server listens on: the guard tells its connections from others by it.
  virtual void set_port(int port) = 0;
  // Call from the server's pre-routing handler: the request has been read; its handler and
  // answer must be done within request_seconds from now.
  virtual void RequestRead() = 0;
  // Connections closed for being slow, and refused for being too many (for logs and tests).
  virtual long slow_closed() const = 0;
  virtual long refused() const = 0;
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_HTTP_GUARD_H_
