// The dashboard's HTTP server: routing, the token check, and the JSON API over the coordinator's
// in-process gRPC channel (dashboard.h).
#include "gonio/dashboard/dashboard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "assets.h"
#include "colour.h"
#include "gonio/proto/channel.h"
#include "gonio/proto/plan.h"
#include "gonio/server/http_guard.h"
#include "gonio/service.grpc.pb.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "httplib.h"
#include "json_writer.h"
#include "openssl/crypto.h"
#include "openssl/evp.h"
#include "openssl/hmac.h"
#include "openssl/rand.h"
#include "spdlog/spdlog.h"
#include "zlib.h"

namespace gonio::dashboard {
namespace {

constexpr char kCookie[] = "gonio_token";
constexpr double kCallSeconds = 60;

// Responses are compressed here, with gzip, and handed to httplib as a sized content provider,
// which it sends as they are. Left to itself, cpp-httplib 0.11 compresses every text and JSON
// body a client accepts Brotli for, and a browser always does: at Brotli's quality 11, 6 s for the
// lobe viewer's 1 MB grid and seconds for three.js on each page load (issue 30: the viewer took
// 17-27 s to become ready). zlib's level 6 takes about 25 ms a megabyte for 40% of the size.
bool Compressible(const std::string& type) {
  return absl::StartsWith(type, "text/") || absl::StartsWith(type, "application/json") ||
         absl::StartsWith(type, "application/javascript") ||
         absl::StartsWith(type, "image/svg+xml");
}

bool AcceptsGzip(const httplib::Request& req) {
  for (absl::string_view part :
       absl::StrSplit(req.get_header_value("Accept-Encoding"), ',', absl::SkipWhitespace())) {
    std::vector<absl::string_view> fields = absl::StrSplit(part, ';');
    if (absl::StripAsciiWhitespace(fields[0]) != "gzip") continue;
    // "gzip;q=0" refuses it.
    double q = 1;
    for (size_t i = 1; i < fields.size(); ++i) {
      absl::string_view f = absl::StripAsciiWhitespace(fields[i]);
      if (absl::ConsumePrefix(&f, "q=") && !absl::SimpleAtod(f, &q)) q = 0;
    }
    return q > 0;
  }
  return false;
}

std::optional<std::string> Gzip(absl::string_view in) {
  z_stream z{};
  if (deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) return std::nullopt;
  std::string out(deflateBound(&z, uLong(in.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = uInt(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  const int rc = deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  if (rc != Z_STREAM_END) return std::nullopt;
  return out;
}

void SendAsIs(const httplib::Request& req, httplib::Response& res) {
  // Errors are short, and the error handler fills in a reply whose body is empty.
  if (res.body.empty() || res.has_header("Content-Encoding") || res.status >= 400) return;
  const std::string type = res.get_header_value("Content-Type");
  if (!Compressible(type)) return;
  auto body = std::make_shared<std::string>();
  if (res.body.size() >= 1024 && AcceptsGzip(req)) {
    if (std::optional<std::string> z = Gzip(res.body)) {
      *body = std::move(*z);
      res.set_header("Content-Encoding", "gzip");
    }
  }
  res.set_header("Vary", "Accept-Encoding");
  if (body->empty()) *body = std::move(res.body);
  res.body.clear();
  res.headers.erase("Content-Type");
  const size_t size = body->size();
  res.set_content_provider(
      size, type, [body](size_t offset, size_t length, httplib::DataSink& sink) {
        return sink.write(body->data() + offset, std::min(length, body->size() - offset));
      });
}

// The routes' registration, each handler followed by SendAsIs.
struct AsIsRoutes {
  httplib::Server& s;
  template <typename H>
  static httplib::Server::Handler Wrap(H h) {
    return [h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
      h(req, res);
      SendAsIs(req, res);
    };
  }
  template <typename H>
  void Get(const std::string& pattern, H h) {
    s.Get(pattern, Wrap(std::move(h)));
  }
  template <typename H>
  void Post(const std::string& pattern, H h) {
    s.Post(pattern, Wrap(std::move(h)));
  }
  template <typename H>
  void set_error_handler(H h) {
    s.set_error_handler(std::move(h));
  }
  template <typename H>
  void set_exception_handler(H h) {
    s.set_exception_handler(std::move(h));
  }
};

// grpc::StatusCode and absl::StatusCode share their numbers (both are google.rpc.Code).
std::string CodeName(grpc::StatusCode c) {
  std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(c));
  return name.empty() ? "UNKNOWN" : name;
}

// The HTTP status that says the same as a gRPC code (google.rpc.Code's documented mapping).
int HttpStatus(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::OK:
      return 200;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      return 400;
    case grpc::StatusCode::UNAUTHENTICATED:
      return 401;
    case grpc::StatusCode::PERMISSION_DENIED:
      return 403;
    case grpc::StatusCode::NOT_FOUND:
      return 404;
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::ABORTED:
    case grpc::StatusCode::FAILED_PRECONDITION:
      return 409;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return 429;
    case grpc::StatusCode::CANCELLED:
      return 499;
    case grpc::StatusCode::UNIMPLEMENTED:
      return 501;
    case grpc::StatusCode::UNAVAILABLE:
      return 503;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return 504;
    default:
      return 500;
  }
}

using client::internal::JsonNumber;

// A number the viewer only draws: six digits (the 1 MB grid halves; the value under the cursor
// and the evaluate API keep all seventeen).
std::string Drawn(double v) {
  return std::isfinite(v) ? absl::StrFormat("%.6g", v) : JsonNumber(v);
}
using client::internal::JsonString;

void SendError(httplib::Response& res, grpc::StatusCode code, const std::string& message) {
  res.status = HttpStatus(code);
  res.set_content(absl::StrCat("{\"code\":\"", CodeName(code), "\",\"code_number\":",
                               static_cast<int>(code), ",\"message\":", JsonString(message), "}"),
                  "application/json");
}

void SendError(httplib::Response& res, const grpc::Status& s) {
  SendError(res, s.error_code(), s.error_message());
}

void SendProto(httplib::Response& res, const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string out;
  if (auto s = google::protobuf::util::MessageToJsonString(m, &out, o); !s.ok()) {
    SendError(res, grpc::StatusCode::INTERNAL, std::string(s.message().data(), s.message().size()));
    return;
  }
  res.set_content(out, "application/json");
}

std::string CookieToken(const httplib::Request& req) {
  const std::string cookies = req.get_header_value("Cookie");
  for (absl::string_view part : absl::StrSplit(cookies, ';')) {
    part = absl::StripAsciiWhitespace(part);
    if (absl::StartsWith(part, absl::StrCat(kCookie, "="))) {
      return std::string(part.substr(sizeof(kCookie)));
    }
  }
  return "";
}

bool HasBearer(const httplib::Request& req) {
  const std::string auth = req.get_header_value("Authorization");  // a copy: views need it alive
  absl::string_view a = absl::StripAsciiWhitespace(auth);
  return a.size() > 7 && absl::EqualsIgnoreCase(a.substr(0, 7), "bearer ");
}

std::string Hex(const unsigned char* p, size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < n; ++i) {
    out += kHex[p[i] >> 4];
    out += kHex[p[i] & 15];
  }
  return out;
}

// Constant-time comparison, so a guess's timing says nothing about the right token.
bool SameSecret(absl::string_view a, absl::string_view b) {
  return a.size() == b.size() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

// The bearer token of a request: the Authorization header, else the login cookie.
std::string RequestToken(const httplib::Request& req) {
  const std::string auth = req.get_header_value("Authorization");
  absl::string_view a = absl::StripAsciiWhitespace(auth);
  if (a.size() > 7 && absl::EqualsIgnoreCase(a.substr(0, 7), "bearer ")) {
    return std::string(absl::StripAsciiWhitespace(a.substr(7)));
  }
  return CookieToken(req);
}

// A query parameter as a number: INVALID_ARGUMENT naming it when absent (and required) or not
// a number.
grpc::Status DoubleParam(const httplib::Request& req, const char* name, bool required,
                         double fallback, double* out) {
  if (!req.has_param(name)) {
    if (required) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, absl::StrCat(name, ": must be set"));
    }
    *out = fallback;
    return grpc::Status::OK;
  }
  const std::string v = req.get_param_value(name);
  if (!absl::SimpleAtod(v, out) || !std::isfinite(*out)) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat(name, ": not a finite number: '", v.substr(0, 64), "'"));
  }
  return grpc::Status::OK;
}

grpc::Status IntParam(const httplib::Request& req, const char* name, int fallback, int lo, int hi,
                      int* out) {
  if (!req.has_param(name)) {
    *out = fallback;
    return grpc::Status::OK;
  }
  const std::string v = req.get_param_value(name);
  if (!absl::SimpleAtoi(v, out)) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat(name, ": not an integer: '", v.substr(0, 64), "'"));
  }
  if (*out < lo || *out > hi) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat(name, ": must be in [", lo, ", ", hi, "], got ", *out));
  }
  return grpc::Status::OK;
}

class DashboardImpl final : public Dashboard {
 public:
  DashboardImpl(const DashboardOptions& options, server::CoordinatorServer* coordinator)
      : options_(options), coordinator_(coordinator) {}
  ~DashboardImpl() override { Stop(); }

  absl::Status Init() {
    if (options_.max_grid_points < 1) {
      return absl::InvalidArgumentError("max_grid_points: must be at least 1");
    }
    const std::string& a = options_.listen_address;
    const size_t colon = a.rfind(':');
    int port = 0;
    if (colon == std::string::npos || !absl::SimpleAtoi(a.substr(colon + 1), &port) || port < 0 ||
        port > 65535) {
      return absl::InvalidArgumentError(
          absl::StrCat("--http-listen ", a, ": expected HOST:PORT (port 0 picks a free one)"));
    }
    std::string host = a.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
      host = host.substr(1, host.size() - 2);
    }
    const bool tls = !options_.tls_cert.empty();
    if (!proto::IsLoopbackAddress(a) && !tls && !options_.insecure) {
      return absl::FailedPreconditionError(absl::StrCat(
          "--http-listen ", a,
          " is not loopback and the coordinator has no --tls-cert: tokens and cookies would "
          "travel in clear; add --tls-cert/--tls-key, listen on 127.0.0.1, or pass --insecure"));
    }
    if (tls) {
      http_ =
          std::make_unique<httplib::SSLServer>(options_.tls_cert.c_str(), options_.tls_key.c_str());
    } else {
      http_ = std::make_unique<httplib::Server>();
    }
    if (!http_->is_valid()) {
      return absl::InvalidArgumentError("--http-listen: the TLS certificate or key does not load");
    }
    // Hosts this dashboard answers to (issue 27: `Host: attacker.example` was served, which is
    // what DNS rebinding needs): the listen address, its loopback names, and --http-host.
    const std::string port_text = port == 0 ? "" : std::to_string(port);
    std::vector<std::string> names = options_.allowed_hosts;
    const bool wildcard = host.empty() || host == "0.0.0.0" || host == "::";
    if (!wildcard) names.push_back(host);
    if (proto::IsLoopbackAddress(a)) {
      for (const char* n : {"localhost", "127.0.0.1", "[::1]"}) names.push_back(n);
    }
    for (std::string n : names) {
      if (n.find(':') != std::string::npos && n.front() != '[') n = "[" + n + "]";  // IPv6
      allowed_hosts_.push_back(absl::AsciiStrToLower(n));
    }
    any_host_ = wildcard && options_.allowed_hosts.empty();
    if (any_host_) {
      spdlog::warn(
          "dashboard on {}: any Host header is answered; name the host with --http-host "
          "to refuse others (DNS rebinding)",
          a);
    }
    if (RAND_bytes(csrf_secret_, sizeof csrf_secret_) != 1) {
      return absl::InternalError("dashboard: no random bytes for the CSRF secret");
    }
    channel_ = coordinator_->InProcessChannel();
    jobs_ = proto::JobService::NewStub(channel_);
    brdf_ = proto::BrdfService::NewStub(channel_);
    // Slow clients wait for their whole request outside the request threads (issue 27:
    // 300 connections trickling a header line every 2 s stalled the dashboard).
    server::HttpGuardOptions guard;
    guard.threads = std::max(2, options_.threads);
    guard.max_connections = options_.max_connections;
    guard.header_seconds = options_.header_seconds;
    guard.request_seconds = kCallSeconds + 30;
    guard_ = server::HttpGuard::Install(http_.get(), guard, tls);
    http_->set_payload_max_length(options_.max_body_bytes);
    http_->set_keep_alive_timeout(2);
    http_->set_read_timeout(10);
    http_->set_write_timeout(10);
    http_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      guard_->RequestRead();
      return Guard(req, res) ? httplib::Server::HandlerResponse::Unhandled
                             : httplib::Server::HandlerResponse::Handled;
    });
    Routes();
    port_ =
        port == 0 ? http_->bind_to_any_port(host) : (http_->bind_to_port(host, port) ? port : -1);
    if (port_ <= 0) {
      return absl::UnavailableError(absl::StrCat("--http-listen ", a, ": cannot bind (in use?)"));
    }
    guard_->set_port(port_);
    thread_ = std::thread([this] { http_->listen_after_bind(); });
    spdlog::info("dashboard on {}://{}:{}/", tls ? "https" : "http", host, port_);
    return absl::OkStatus();
  }

  int port() const override { return port_; }

  void Stop() override {
    if (http_ != nullptr) http_->stop();
    if (thread_.joinable()) thread_.join();
  }

 private:
  // Who is calling: nullopt (and the response filled) when the request may not go on. Without
  // --tokens everyone is an admin, as gRPC lets everyone do everything.
  std::optional<server::CoordinatorServer::TokenHolder> Caller(const httplib::Request& req,
                                                               httplib::Response& res,
                                                               std::string* token) {
    if (!coordinator_->tokens_required())
      return server::CoordinatorServer::TokenHolder{"admin", ""};
    *token = RequestToken(req);
    if (token->empty()) {
      // The gRPC token check's messages (server/auth.cpp).
      SendError(res, grpc::StatusCode::UNAUTHENTICATED,
                "no token: send the header `Authorization: Bearer <token>` or log in");
      return std::nullopt;
    }
    std::optional<server::CoordinatorServer::TokenHolder> who = coordinator_->Authenticate(*token);
    if (!who) SendError(res, grpc::StatusCode::UNAUTHENTICATED, "unknown token");
    return who;
  }

  // Runs `call` as `method` for the request's caller: the token and role check, then the
  // in-process call with the caller's token in its metadata (ownership checks use it).
  template <typename Call>
  void Rpc(const httplib::Request& req, httplib::Response& res, const char* method, Call call) {
    std::string token;
    const std::optional<server::CoordinatorServer::TokenHolder> who = Caller(req, res, &token);
    if (!who) return;
    if (coordinator_->tokens_required() &&
        !server::CoordinatorServer::RoleMayCall(who->role, method)) {
      SendError(res, grpc::StatusCode::PERMISSION_DENIED,
                absl::StrCat(who->name, " (role ", who->role, ") may not call ", method));
      return;
    }
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::milliseconds(int64_t(kCallSeconds * 1000)));
    if (!token.empty()) ctx.AddMetadata("authorization", absl::StrCat("Bearer ", token));
    call(ctx);
  }

  static std::string JobId(const httplib::Request& req) { return req.matches[1]; }

  // The per-session CSRF token (issue 27): an HMAC of the session's bearer token (or of nothing,
  // without --tokens) under a secret of this process. /api/whoami gives it to the page, which
  // sends it back as X-Gonio-Csrf on every POST; a page of another origin (another port of the
  // same host included) can make the browser send the cookie but cannot read the token.
  std::string CsrfToken(const std::string& session) const {
    unsigned char mac[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    HMAC(EVP_sha256(), csrf_secret_, sizeof csrf_secret_,
         reinterpret_cast<const unsigned char*>(session.data()), session.size(), mac, &n);
    return Hex(mac, n);
  }

  bool HostAllowed(const httplib::Request& req) const {
    if (any_host_) return true;
    std::string h = absl::AsciiStrToLower(req.get_header_value("Host"));
    const std::string suffix = ":" + std::to_string(port_);
    if (absl::EndsWith(h, suffix)) h.resize(h.size() - suffix.size());
    for (const std::string& a : allowed_hosts_) {
      if (h == a) return true;
    }
    return false;
  }

  // Before any route: the Host check on every request; on a POST, a browser's cross-origin
  // request is refused (Sec-Fetch-Site, Origin), and one that rides on the cookie (or on no
  // token at all) must carry the session's CSRF token. A call with an Authorization header is a
  // program's (a browser never adds one across sites), as over gRPC. False: refused, `res` set.
  bool Guard(const httplib::Request& req, httplib::Response& res) {
    if (!HostAllowed(req)) {
      SendError(res, grpc::StatusCode::PERMISSION_DENIED,
                absl::StrCat("Host '", req.get_header_value("Host").substr(0, 100),
                             "' is not this dashboard's (the coordinator's --http-host)"));
      return false;
    }
    if (req.method != "POST") return true;
    const std::string site = req.get_header_value("Sec-Fetch-Site");
    if (!site.empty() && site != "same-origin" && site != "none") {
      SendError(
          res, grpc::StatusCode::PERMISSION_DENIED,
          absl::StrCat("cross-origin request refused (Sec-Fetch-Site: ", site.substr(0, 32), ")"));
      return false;
    }
    const std::string origin = req.get_header_value("Origin");
    if (!origin.empty()) {
      const std::string self = absl::StrCat(options_.tls_cert.empty() ? "http://" : "https://",
                                            absl::AsciiStrToLower(req.get_header_value("Host")));
      if (absl::AsciiStrToLower(origin) != self) {
        SendError(
            res, grpc::StatusCode::PERMISSION_DENIED,
            absl::StrCat("cross-origin request refused (Origin: ", origin.substr(0, 100), ")"));
        return false;
      }
    }
    if (req.path == "/login" || req.path == "/logout" || HasBearer(req)) return true;
    const std::string given = req.get_header_value("X-Gonio-Csrf");
    if (!SameSecret(given, CsrfToken(CookieToken(req)))) {
      SendError(res, grpc::StatusCode::PERMISSION_DENIED,
                given.empty()
                    ? "no CSRF token: send the header X-Gonio-Csrf with /api/whoami's csrf"
                    : "wrong CSRF token (X-Gonio-Csrf): reload the page");
      return false;
    }
    return true;
  }

  void Routes() {
    AsIsRoutes s{*http_};
    // Pages and assets. The pages themselves carry no data; the API checks every call. A page
    // request without a valid token gets the login page.
    auto page = [this](const httplib::Request& req, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      if (coordinator_->tokens_required() && !coordinator_->Authenticate(RequestToken(req))) {
        const Asset* login = FindAsset("login.html");
        res.set_content(std::string(login->data, login->size), login->mime);
        return;
      }
      const Asset* index = FindAsset("index.html");
      res.set_content(std::string(index->data, index->size), index->mime);
    };
    s.Get("/", page);
    s.Get("/index.html", page);
    s.Get(R"(/static/([A-Za-z0-9._-]+))", [](const httplib::Request& req, httplib::Response& res) {
      const Asset* a = FindAsset(req.matches[1]);
      if (a == nullptr || absl::EndsWith(a->name, ".html")) {
        SendError(res, grpc::StatusCode::NOT_FOUND, absl::StrCat("no file ", req.matches[1].str()));
        return;
      }
      res.set_header("Cache-Control", "max-age=300");
      res.set_content(std::string(a->data, a->size), a->mime);
    });
    s.Post("/login", [this](const httplib::Request& req, httplib::Response& res) {
      const std::string token =
          std::string(absl::StripAsciiWhitespace(req.get_param_value("token")));
      if (!coordinator_->tokens_required() || coordinator_->Authenticate(token)) {
        if (coordinator_->tokens_required()) {
          // SameSite=Strict: another site's form cannot post with it (no CSRF on cancel, retry).
          res.set_header("Set-Cookie",
                         absl::StrCat(kCookie, "=", token, "; Path=/; HttpOnly; SameSite=Strict",
                                      options_.tls_cert.empty() ? "" : "; Secure"));
        }
        res.status = 303;
        res.set_header("Location", "/");
        return;
      }
      const Asset* login = FindAsset("login.html");
      std::string html(login->data, login->size);
      const std::string marker = "<!--error-->";
      if (size_t at = html.find(marker); at != std::string::npos) {
        html.replace(at, marker.size(), "<p class=\"error\" role=\"alert\">Unknown token.</p>");
      }
      res.status = 401;
      res.set_content(html, login->mime);
    });
    s.Post("/logout", [](const httplib::Request&, httplib::Response& res) {
      res.set_header("Set-Cookie",
                     absl::StrCat(kCookie, "=; Path=/; Max-Age=0; HttpOnly; SameSite=Strict"));
      res.status = 303;
      res.set_header("Location", "/");
    });

    s.Get("/api/whoami", [this](const httplib::Request& req, httplib::Response& res) {
      std::string token;
      const std::optional<server::CoordinatorServer::TokenHolder> who = Caller(req, res, &token);
      if (!who) return;
      res.set_header("Cache-Control", "no-store");
      res.set_content(
          absl::StrCat("{\"name\":", JsonString(who->name), ",\"role\":", JsonString(who->role),
                       ",\"tokens_required\":", coordinator_->tokens_required() ? "true" : "false",
                       ",\"csrf\":", JsonString(CsrfToken(CookieToken(req))), "}"),
          "application/json");
    });
    s.Get("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
      Rpc(req, res, "/gonio.proto.JobService/List", [&](grpc::ClientContext& ctx) {
        // One page (issue 27): ?limit=N&page_token=T&order=newest|oldest, as the RPC.
        proto::ListJobsRequest q;
        int limit = 0;
        if (grpc::Status st = IntParam(req, "limit", 0, 0, 1 << 20, &limit); !st.ok()) {
          return SendError(res, st);
        }
        q.set_limit(uint32_t(limit));
        q.set_page_token(req.get_param_value("page_token"));
        const std::string order = req.has_param("order") ? req.get_param_value("order") : "oldest";
        if (order != "oldest" && order != "newest") {
          return SendError(
              res, grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("order: must be oldest or newest, got '", order.substr(0, 64), "'"));
        }
        q.set_newest_first(order == "newest");
        proto::ListJobsResponse r;
        const grpc::Status st = jobs_->List(&ctx, q, &r);
        st.ok() ? SendProto(res, r) : SendError(res, st);
      });
    });
    s.Get("/api/workers", [this](const httplib::Request& req, httplib::Response& res) {
      Rpc(req, res, "/gonio.proto.JobService/ListWorkers", [&](grpc::ClientContext& ctx) {
        proto::ListWorkersResponse r;
        const grpc::Status st = jobs_->ListWorkers(&ctx, proto::ListWorkersRequest(), &r);
        st.ok() ? SendProto(res, r) : SendError(res, st);
      });
    });
    s.Get(R"(/api/jobs/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
      Rpc(req, res, "/gonio.proto.JobService/Detail", [&](grpc::ClientContext& ctx) {
        proto::JobDetailRequest q;
        q.set_job_id(JobId(req));
        proto::JobDetail r;
        const grpc::Status st = jobs_->Detail(&ctx, q, &r);
        st.ok() ? SendProto(res, r) : SendError(res, st);
      });
    });
    s.Post(R"(/api/jobs/([^/]+)/cancel)",
           [this](const httplib::Request& req, httplib::Response& res) {
             Rpc(req, res, "/gonio.proto.JobService/Cancel", [&](grpc::ClientContext& ctx) {
               proto::CancelJobRequest q;
               q.set_job_id(JobId(req));
               proto::JobStatus r;
               const grpc::Status st = jobs_->Cancel(&ctx, q, &r);
               st.ok() ? SendProto(res, r) : SendError(res, st);
             });
           });
    s.Post(R"(/api/jobs/([^/]+)/delete)",
           [this](const httplib::Request& req, httplib::Response& res) {
             Rpc(req, res, "/gonio.proto.JobService/Delete", [&](grpc::ClientContext& ctx) {
               proto::DeleteJobRequest q;
               q.set_job_id(JobId(req));
               proto::DeleteJobResponse r;
               const grpc::Status st = jobs_->Delete(&ctx, q, &r);
               st.ok() ? SendProto(res, r) : SendError(res, st);
             });
           });
    s.Post(R"(/api/jobs/([^/]+)/retry)",
           [this](const httplib::Request& req, httplib::Response& res) {
             Rpc(req, res, "/gonio.proto.JobService/Retry", [&](grpc::ClientContext& ctx) {
               proto::RetryJobRequest q;
               q.set_job_id(JobId(req));
               proto::JobStatus r;
               const grpc::Status st = jobs_->Retry(&ctx, q, &r);
               st.ok() ? SendProto(res, r) : SendError(res, st);
             });
           });
    s.Get(R"(/api/jobs/([^/]+)/describe)",
          [this](const httplib::Request& req, httplib::Response& res) {
            Rpc(req, res, "/gonio.proto.BrdfService/Describe", [&](grpc::ClientContext& ctx) {
              proto::DescribeRequest q;
              q.set_job_id(JobId(req));
              proto::DescribeResponse r;
              const grpc::Status st = brdf_->Describe(&ctx, q, &r);
              st.ok() ? SendProto(res, r) : SendError(res, st);
            });
          });
    s.Get(R"(/api/jobs/([^/]+)/albedo)",
          [this](const httplib::Request& req, httplib::Response& res) {
            Rpc(req, res, "/gonio.proto.BrdfService/Albedo", [&](grpc::ClientContext& ctx) {
              proto::AlbedoRequest q;
              q.set_job_id(JobId(req));
              double theta = 0, phi = 0;
              if (grpc::Status st = DoubleParam(req, "theta", false, 0, &theta); !st.ok()) {
                return SendError(res, st);
              }
              if (grpc::Status st = DoubleParam(req, "phi", false, 0, &phi); !st.ok()) {
                return SendError(res, st);
              }
              q.mutable_incident()->set_theta_deg(theta);
              q.mutable_incident()->set_phi_deg(phi);
              proto::AlbedoResponse r;
              const grpc::Status st = brdf_->Albedo(&ctx, q, &r);
              st.ok() ? SendProto(res, r) : SendError(res, st);
            });
          });
    s.Post(R"(/api/jobs/([^/]+)/evaluate)", [this](const httplib::Request& req,
                                                   httplib::Response& res) {
      Rpc(req, res, "/gonio.proto.BrdfService/Evaluate", [&](grpc::ClientContext& ctx) {
        proto::EvaluateRequest q;
        if (auto st = google::protobuf::util::JsonStringToMessage(req.body, &q); !st.ok()) {
          return SendError(res, grpc::StatusCode::INVALID_ARGUMENT,
                           absl::StrCat("body: not an EvaluateRequest in JSON: ",
                                        std::string(st.message().data(), st.message().size())));
        }
        q.set_job_id(JobId(req));
        proto::EvaluateResponse r;
        const grpc::Status st = brdf_->Evaluate(&ctx, q, &r);
        st.ok() ? SendProto(res, r) : SendError(res, st);
      });
    });
    s.Get(R"(/api/jobs/([^/]+)/grid)", [this](const httplib::Request& req, httplib::Response& res) {
      Rpc(req, res, "/gonio.proto.BrdfService/Evaluate",
          [&](grpc::ClientContext& ctx) { Grid(req, res, ctx); });
    });

    // Errors httplib answers itself (no route, a body over the limit) as JSON too.
    s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413) {
        SendError(res, grpc::StatusCode::RESOURCE_EXHAUSTED,
                  "request larger than the dashboard accepts");
        res.status = 413;
      } else if (res.status == 404) {
        SendError(res, grpc::StatusCode::NOT_FOUND, absl::StrCat("no page or API ", req.path));
      } else if (res.status == 400) {
        SendError(res, grpc::StatusCode::INVALID_ARGUMENT,
                  "malformed HTTP request (a POST needs a Content-Length: send an empty body)");
      } else {
        const int code = res.status;
        SendError(res,
                  code >= 500 ? grpc::StatusCode::INTERNAL : grpc::StatusCode::INVALID_ARGUMENT,
                  absl::StrCat("HTTP ", code));
        res.status = code;
      }
    });
    s.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          std::string what = "unknown error";
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            what = e.what();
          } catch (...) {
          }
          SendError(res, grpc::StatusCode::INTERNAL, what);
        });
  }

  // The lobe viewer's data: Evaluate on a theta x phi grid of outgoing directions, with colours.
  void Grid(const httplib::Request& req, httplib::Response& res, grpc::ClientContext& ctx) {
    double theta_i = 0, phi_i = 0;
    int n_theta = 0, n_phi = 0;
    for (grpc::Status st : {DoubleParam(req, "theta_i", true, 0, &theta_i),
                            DoubleParam(req, "phi_i", false, 0, &phi_i),
                            IntParam(req, "n_theta", 18, 1, 1 << 20, &n_theta),
                            IntParam(req, "n_phi", 36, 1, 1 << 20, &n_phi)}) {
      if (!st.ok()) return SendError(res, st);
    }
    const int64_t points = int64_t(n_theta) * n_phi;
    if (points > options_.max_grid_points) {
      return SendError(res, grpc::StatusCode::INVALID_ARGUMENT,
                       absl::StrCat("n_theta x n_phi: at most ", options_.max_grid_points,
                                    " directions per grid, got ", points, "; ask for fewer"));
    }
    const std::string side = req.has_param("side") ? req.get_param_value("side") : "reflect";
    if (side != "reflect" && side != "transmit") {
      return SendError(
          res, grpc::StatusCode::INVALID_ARGUMENT,
          absl::StrCat("side: must be reflect or transmit, got '", side.substr(0, 64), "'"));
    }
    // The plan's bins, for the colours (and NOT_FOUND / FAILED_PRECONDITION as Describe says).
    proto::DescribeRequest dq;
    dq.set_job_id(JobId(req));
    proto::DescribeResponse d;
    {
      grpc::ClientContext dctx;
      dctx.set_deadline(ctx.deadline());
      if (const std::string token = RequestToken(req); !token.empty()) {
        dctx.AddMetadata("authorization", absl::StrCat("Bearer ", token));
      }
      if (grpc::Status st = brdf_->Describe(&dctx, dq, &d); !st.ok()) return SendError(res, st);
    }
    proto::EvaluateRequest q;
    q.set_job_id(JobId(req));
    std::vector<double> thetas(n_theta), phis(n_phi);
    const double t0 = side == "reflect" ? 0.0 : 90.0;
    for (int i = 0; i < n_theta; ++i) thetas[i] = t0 + (i + 0.5) * 90.0 / n_theta;
    for (int j = 0; j < n_phi; ++j) phis[j] = j * 360.0 / n_phi;
    for (int i = 0; i < n_theta; ++i) {
      for (int j = 0; j < n_phi; ++j) {
        proto::Direction* in = q.add_incoming();
        in->set_theta_deg(theta_i);
        in->set_phi_deg(phi_i);
        proto::Direction* out = q.add_outgoing();
        out->set_theta_deg(thetas[i]);
        out->set_phi_deg(phis[j]);
      }
    }
    proto::EvaluateResponse r;
    if (grpc::Status st = brdf_->Evaluate(&ctx, q, &r); !st.ok()) {
      return SendError(res, st);
    }
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(d.plan());
    absl::StatusOr<std::vector<client::Xyz>> w = client::XyzWeightsD65(bins);
    std::string out = "{\"wavelength_nm\":[";
    for (int b = 0; b < r.wavelength_nm_size(); ++b) {
      absl::StrAppend(&out, b ? "," : "", JsonNumber(r.wavelength_nm(b)));
    }
    out += "],\"theta_deg\":[";
    for (int i = 0; i < n_theta; ++i) absl::StrAppend(&out, i ? "," : "", JsonNumber(thetas[i]));
    out += "],\"phi_deg\":[";
    for (int j = 0; j < n_phi; ++j) absl::StrAppend(&out, j ? "," : "", JsonNumber(phis[j]));
    out += "],\"value\":[";
    for (int k = 0; k < r.value_size(); ++k) {
      out += k ? ",[" : "[";
      for (int b = 0; b < r.value(k).value_size(); ++b) {
        absl::StrAppend(&out, b ? "," : "", Drawn(r.value(k).value(b)));
      }
      out += "]";
    }
    out += "],\"rgb\":[";
    for (int k = 0; k < r.value_size(); ++k) {
      // The spectrum's colour under D65 (client/colour), scaled to full brightness: the lobe's
      // radius already shows how much, the colour shows which hue.
      client::Xyz xyz;
      if (w.ok() && int(w->size()) == r.value(k).value_size()) {
        for (int b = 0; b < r.value(k).value_size(); ++b) {
          xyz.x += r.value(k).value(b) * (*w)[b].x;
          xyz.y += r.value(k).value(b) * (*w)[b].y;
          xyz.z += r.value(k).value(b) * (*w)[b].z;
        }
      }
      client::Rgb c = client::XyzToLinearSrgb(xyz);
      c.r = std::max(0.0, c.r), c.g = std::max(0.0, c.g), c.b = std::max(0.0, c.b);
      const double m = std::max({c.r, c.g, c.b});
      if (m > 0) c.r /= m, c.g /= m, c.b /= m;
      absl::StrAppend(&out, k ? "," : "", "[", Drawn(client::SrgbEncode(c.r)), ",",
                      Drawn(client::SrgbEncode(c.g)), ",", Drawn(client::SrgbEncode(c.b)), "]");
    }
    out += "]}";
    res.set_content(out, "application/json");
  }

  DashboardOptions options_;
  server::CoordinatorServer* coordinator_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<proto::JobService::Stub> jobs_;
  std::unique_ptr<proto::BrdfService::Stub> brdf_;
  std::shared_ptr<server::HttpGuard> guard_;  // outlives http_'s listen loop (Stop joins it)
  std::unique_ptr<httplib::Server> http_;
  std::vector<std::string> allowed_hosts_;  // lower case, without the port
  bool any_host_ = false;
  unsigned char csrf_secret_[32] = {};
  int port_ = 0;
  std::thread thread_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<Dashboard>> Dashboard::Start(
    const DashboardOptions& options, server::CoordinatorServer* coordinator) {
  auto d = std::make_unique<DashboardImpl>(options, coordinator);
  if (absl::Status s = d->Init(); !s.ok()) return s;
  return std::unique_ptr<Dashboard>(std::move(d));
}

}  // namespace gonio::dashboard
