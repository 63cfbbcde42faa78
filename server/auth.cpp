#include "auth.h"

#include <sys/stat.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gonio/proto/channel.h"
#include "openssl/bio.h"
#include "openssl/evp.h"
#include "openssl/pem.h"
#include "openssl/sha.h"
#include "openssl/x509.h"
#include "spdlog/spdlog.h"

namespace gonio::server {
namespace {

constexpr size_t kMinTokenChars = 16;
constexpr int64_t kRecheckMs = 1000;

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string Sha256(absl::string_view s) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(s.data()), s.size(), digest);
  return std::string(reinterpret_cast<const char*>(digest), sizeof digest);
}

absl::StatusOr<std::string> ReadFile(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": cannot read"));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The method table. A method not named here is admin only.
struct MethodRoles {
  const char* prefix;  // a service ("/pkg.Service/") or one method
  bool client, worker;
};
constexpr MethodRoles kMethods[] = {
    {"/gonio.proto.JobService/", true, false},
    {"/gonio.proto.BrdfService/", true, false},
    {"/gonio.proto.WorkerService/", false, true},
    // Reflection describes the services, not the data: any role.
    {"/grpc.reflection.v1alpha.ServerReflection/", true, true},
};
constexpr char kHealthPrefix[] = "/grpc.health.v1.Health/";

// The certificate chain and key checked with OpenSSL before gRPC sees them, so a wrong file is
// named at start instead of failing every handshake later.
absl::Status CheckCertAndKey(const std::string& cert_pem, const std::string& cert_path,
                             const std::string& key_pem, const std::string& key_path) {
  BIO* cb = BIO_new_mem_buf(cert_pem.data(), static_cast<int>(cert_pem.size()));
  X509* cert = PEM_read_bio_X509(cb, nullptr, nullptr, nullptr);
  BIO_free(cb);
  if (cert == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-cert ", cert_path, ": not a PEM certificate"));
  }
  BIO* kb = BIO_new_mem_buf(key_pem.data(), static_cast<int>(key_pem.size()));
  EVP_PKEY* key = PEM_read_bio_PrivateKey(kb, nullptr, nullptr, nullptr);
  BIO_free(kb);
  absl::Status s;
  if (key == nullptr) {
    s = absl::InvalidArgumentError(
        absl::StrCat("--tls-key ", key_path, ": not a PEM private key (or it has a passphrase)"));
  } else if (X509_check_private_key(cert, key) != 1) {
    s = absl::InvalidArgumentError(
        absl::StrCat("--tls-key ", key_path, ": does not match the certificate ", cert_path));
  }
  EVP_PKEY_free(key);
  X509_free(cert);
  return s;
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kClient:
      return "client";
    case Role::kWorker:
      return "worker";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

bool MethodAllowed(absl::string_view path, Role role) {
  if (role == Role::kAdmin) return true;
  if (absl::StartsWith(path, kHealthPrefix)) return true;
  for (const MethodRoles& m : kMethods) {
    if (absl::StartsWith(path, m.prefix)) return role == Role::kClient ? m.client : m.worker;
  }
  return false;
}

absl::StatusOr<std::map<std::string, Caller>> ParseTokens(const std::string& text,
                                                          const std::string& path) {
  std::map<std::string, Caller> out;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    const std::vector<absl::string_view> f =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrCat("--tokens ", path, ":", line_no, ": ", why));
    };
    if (f.size() != 3 && f.size() != 4) return bad("expected `TOKEN ROLE NAME [GROUP,...]`");
    Caller c;
    if (f[1] == "client") {
      c.role = Role::kClient;
    } else if (f[1] == "worker") {
      c.role = Role::kWorker;
    } else if (f[1] == "admin") {
      c.role = Role::kAdmin;
    } else {
      return bad(absl::StrCat("role '", f[1], "': must be client, worker or admin"));
    }
    if (f[0].size() < kMinTokenChars) {
      return bad(absl::StrCat("token shorter than ", kMinTokenChars,
                              " characters (make one with `openssl rand -hex 32`)"));
    }
    c.name = std::string(f[2]);
    if (f.size() == 4) {
      for (absl::string_view g : absl::StrSplit(f[3], ',', absl::SkipEmpty())) {
        c.groups.emplace_back(g);
      }
    }
    if (!out.emplace(Sha256(f[0]), std::move(c)).second) return bad("token given twice");
  }
  return out;
}

absl::StatusOr<std::unique_ptr<TokenTable>> TokenTable::Load(const std::string& path) {
  std::unique_ptr<TokenTable> t(new TokenTable(path));
  if (absl::Status s = t->Reload(); !s.ok()) return s;
  return t;
}

absl::Status TokenTable::Reload() {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) {
    std::lock_guard lock(mu_);
    checked_ms_ = NowMs();
    return absl::InvalidArgumentError(absl::StrCat("--tokens ", path_, ": cannot read"));
  }
  absl::StatusOr<std::string> text = ReadFile(path_, "--tokens");
  absl::StatusOr<std::map<std::string, Caller>> table =
      text.ok() ? ParseTokens(*text, path_) : text.status();
  std::lock_guard lock(mu_);
  checked_ms_ = NowMs();
  // Remember this version of the file even when it is bad, so it is not re-read and re-logged
  // every second; the next change is read again.
  mtime_ns_ = int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  size_ = st.st_size;
  inode_ = st.st_ino;
  if (!table.ok()) return table.status();
  if ((st.st_mode & 0077) != 0) {
    spdlog::warn("--tokens {}: readable by group or others (chmod 600 it)", path_);
  }
  by_hash_ = std::move(*table);
  return absl::OkStatus();
}

void TokenTable::MaybeReload() {
  {
    std::lock_guard lock(mu_);
    const int64_t now = NowMs();
    if (now - checked_ms_ < kRecheckMs) return;
    checked_ms_ = now;
    struct stat st {};
    if (::stat(path_.c_str(), &st) != 0) return;  // gone for a moment (an editor's rename)
    const int64_t mtime = int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
    if (mtime == mtime_ns_ && st.st_size == size_ && st.st_ino == inode_) return;
  }
  if (absl::Status s = Reload(); !s.ok()) {
    spdlog::error("{} (keeping the previous tokens)", std::string(s.message()));
  } else {
    spdlog::info("--tokens {}: reloaded, {} token(s)", path_, size());
  }
}

std::optional<Caller> TokenTable::Find(absl::string_view token) {
  MaybeReload();
  const std::string hash = Sha256(token);
  std::lock_guard lock(mu_);
  auto it = by_hash_.find(hash);
  if (it == by_hash_.end()) return std::nullopt;
  return it->second;
}

std::set<std::string> TokenTable::Peers(const Caller& caller) {
  MaybeReload();
  std::set<std::string> out = {caller.name};
  if (caller.groups.empty()) return out;
  const std::set<std::string> mine(caller.groups.begin(), caller.groups.end());
  std::lock_guard lock(mu_);
  for (const auto& [hash, c] : by_hash_) {
    for (const std::string& g : c.groups) {
      if (mine.count(g) != 0) {
        out.insert(c.name);
        break;
      }
    }
  }
  return out;
}

size_t TokenTable::size() const {
  std::lock_guard lock(mu_);
  return by_hash_.size();
}

absl::string_view BearerToken(absl::string_view authorization) {
  authorization = absl::StripAsciiWhitespace(authorization);
  if (authorization.size() < 7 || !absl::EqualsIgnoreCase(authorization.substr(0, 7), "bearer ")) {
    return {};
  }
  return absl::StripAsciiWhitespace(authorization.substr(7));
}

grpc::Status TokenAuthProcessor::Process(const InputMetadata& auth_metadata, grpc::AuthContext*,
                                         OutputMetadata*, OutputMetadata*) {
  absl::string_view path;
  if (auto it = auth_metadata.find(":path"); it != auth_metadata.end()) {
    path = absl::string_view(it->second.data(), it->second.size());
  }
  // Probes (Kubernetes, load balancers) carry no token; health says nothing about the data.
  if (absl::StartsWith(path, kHealthPrefix)) return grpc::Status::OK;
  auto it = auth_metadata.find("authorization");
  const absl::string_view token =
      it == auth_metadata.end()
          ? absl::string_view()
          : BearerToken(absl::string_view(it->second.data(), it->second.size()));
  if (token.empty()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "no token: send the metadata `authorization: Bearer <token>` "
                        "(gonio: --token-file FILE or $GONIO_TOKEN)");
  }
  const std::optional<Caller> caller = tokens_->Find(token);
  if (!caller) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "unknown token");
  if (!MethodAllowed(path, caller->role)) {
    return grpc::Status(
        grpc::StatusCode::PERMISSION_DENIED,
        absl::StrCat(caller->name, " (role ", RoleName(caller->role), ") may not call ", path));
  }
  return grpc::Status::OK;
}

std::optional<Caller> CallerOf(const grpc::ServerContext& context, TokenTable* tokens) {
  if (tokens == nullptr) return std::nullopt;
  const auto& md = context.client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) return std::nullopt;
  const absl::string_view token =
      BearerToken(absl::string_view(it->second.data(), it->second.size()));
  if (token.empty()) return std::nullopt;
  return tokens->Find(token);
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const std::string& listen_address, const ServerSecurity& security, TokenTable* tokens) {
  const bool tls = !security.tls_cert.empty() || !security.tls_key.empty();
  const bool mutual = !security.tls_ca.empty();
  const bool loopback = proto::IsLoopbackAddress(listen_address);
  if (tls && (security.tls_cert.empty() || security.tls_key.empty())) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key: give both");
  }
  if (mutual && !tls) {
    return absl::InvalidArgumentError(
        "--tls-ca (client certificates) needs --tls-cert and --tls-key");
  }
  if (!loopback) {
    if (!tls && tokens != nullptr) {
      return absl::FailedPreconditionError(
          absl::StrCat("--listen ", listen_address,
                       " is not loopback: tokens would travel in clear; add "
                       "--tls-cert and --tls-key"));
    }
    if (!security.insecure && (!tls || (tokens == nullptr && !mutual))) {
      return absl::FailedPreconditionError(absl::StrCat(
          "--listen ", listen_address, " is not loopback and has no ",
          tls ? "--tokens (or --tls-ca for client certificates)" : "TLS and no --tokens",
          ": anyone who reaches the port could submit, cancel and read every job. Add "
          "--tls-cert/--tls-key and --tokens (README: TLS and tokens), listen on 127.0.0.1, "
          "or pass --insecure on a network you trust"));
    }
  }

  std::shared_ptr<grpc::ServerCredentials> creds;
  if (tls) {
    absl::StatusOr<std::string> cert = ReadFile(security.tls_cert, "--tls-cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadFile(security.tls_key, "--tls-key");
    if (!key.ok()) return key.status();
    if (absl::Status s = CheckCertAndKey(*cert, security.tls_cert, *key, security.tls_key);
        !s.ok()) {
      return s;
    }
    grpc::SslServerCredentialsOptions ssl(
        mutual ? GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY
               : GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
    if (mutual) {
      absl::StatusOr<std::string> ca = ReadFile(security.tls_ca, "--tls-ca");
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = std::move(*ca);
    }
    ssl.pem_key_cert_pairs.push_back({std::move(*key), std::move(*cert)});
    creds = grpc::SslServerCredentials(ssl);
  } else if (tokens != nullptr) {
    // gRPC's plaintext credentials take no metadata processor; local credentials are plaintext
    // too and do, and they accept only peers on this machine, which the listen address is.
    creds = grpc::experimental::LocalServerCredentials(
        absl::StartsWith(listen_address, "unix") ? UDS : LOCAL_TCP);
  } else {
    return grpc::InsecureServerCredentials();
  }
  if (tokens != nullptr)
    creds->SetAuthMetadataProcessor(std::make_shared<TokenAuthProcessor>(tokens));
  return creds;
}

}  // namespace gonio::server
