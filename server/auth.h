// Who may call what on the coordinator: bearer tokens from a file, roles, and the server
// credentials (TLS, mutual TLS, or plaintext on loopback). Private to gonio_server.
//
// Tokens file (--tokens FILE): one `TOKEN ROLE NAME [GROUP,...]` per line, blank lines and `#`
// comments ignored; ROLE is client, worker or admin; NAME is who the caller is (a job records the
// name of the client that submitted it); the optional comma-separated GROUPs share jobs: a client
// sees (status, list, watch, logs, detail, download, queries) its own jobs and those of every
// NAME that shares a group with it (issue 27), and changes (cancel, priority, retry, delete) its
// own only. Tokens are at least 16 characters and unique. The file is read
// again when its modification time, size or inode changes (looked at no more than once a second)
// and on Reload (SIGHUP); a file that no longer parses keeps the previous table and logs why.
//
// The check is in one place, TokenAuthProcessor, which gRPC runs before any handler: no
// `authorization: Bearer <token>` metadata, or an unknown token, is UNAUTHENTICATED; a known token
// whose role may not call the method (MethodAllowed) is PERMISSION_DENIED. The services only ask
// CallerOf who is calling, for ownership (a client cancels only its own jobs).
#ifndef GONIO_SERVER_AUTH_H_
#define GONIO_SERVER_AUTH_H_

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/security/auth_metadata_processor.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_context.h"

namespace gonio::server {

enum class Role { kClient, kWorker, kAdmin };
const char* RoleName(Role role);

struct Caller {
  Role role = Role::kClient;
  std::string name;
  std::vector<std::string> groups;  // from the tokens file's optional fourth field
};

// Whether `role` may call the gRPC method `path` ("/gonio.proto.JobService/Submit"). client:
// JobService and BrdfService; worker: WorkerService; admin: everything. Health checks need no
// token (see TokenAuthProcessor); reflection takes any role; any other method admin only.
bool MethodAllowed(absl::string_view path, Role role);

// The table parsed from the text of a tokens file. INVALID_ARGUMENT naming `path` and the line.
absl::StatusOr<std::map<std::string, Caller>> ParseTokens(const std::string& text,
                                                          const std::string& path);

// The tokens file, reloaded as described above. Thread-safe.
class TokenTable {
 public:
  // Reads the file; INVALID_ARGUMENT when it cannot be read or parsed.
  static absl::StatusOr<std::unique_ptr<TokenTable>> Load(const std::string& path);

  // The caller holding `token`, after reloading the file if it changed.
  std::optional<Caller> Find(absl::string_view token);
  // Reads the file now. On error the previous table stays and the error is returned.
  absl::Status Reload();
  // The names whose jobs `caller` may see: its own and those of every name that shares one of its
  // groups (issue 27). An admin's answer is the same; callers test for admin first.
  std::set<std::string> Peers(const Caller& caller);
  size_t size() const;

 private:
  explicit TokenTable(std::string path) : path_(std::move(path)) {}
  void MaybeReload();

  const std::string path_;
  mutable std::mutex mu_;
  // Keyed by the token's SHA-256, so a lookup's timing says nothing about the tokens' bytes.
  std::map<std::string, Caller> by_hash_;  // guarded by mu_
  int64_t checked_ms_ = 0;                 // guarded by mu_
  int64_t mtime_ns_ = -1, size_ = -1;      // guarded by mu_
  ino_t inode_ = 0;                        // guarded by mu_
};

// The bearer token of a call's metadata ("authorization: Bearer <token>"), or empty.
absl::string_view BearerToken(absl::string_view authorization);

// gRPC's hook for per-call authentication, run before the handler (see the file comment).
class TokenAuthProcessor final : public grpc::AuthMetadataProcessor {
 public:
  explicit TokenAuthProcessor(TokenTable* tokens) : tokens_(tokens) {}
  bool IsBlocking() const override { return false; }  // a map lookup, at most a small file read
  grpc::Status Process(const InputMetadata& auth_metadata, grpc::AuthContext* context,
                       OutputMetadata* consumed_auth_metadata,
                       OutputMetadata* response_metadata) override;

 private:
  TokenTable* tokens_;
};

// The caller of a call that TokenAuthProcessor let through; nullopt when `tokens` is null (no
// --tokens: every caller may do everything) or the token vanished since (a reload).
std::optional<Caller> CallerOf(const grpc::ServerContext& context, TokenTable* tokens);

// What the coordinator listens with.
struct ServerSecurity {
  std::string tls_cert, tls_key;  // PEM files: TLS when set
  std::string tls_ca;             // PEM file: require client certificates signed by it
  bool insecure = false;          // allow a non-loopback address without TLS
};

// Credentials for listening on `listen_address`, with `tokens` (may be null) checked on every
// call. Refuses (FAILED_PRECONDITION, saying what to add) a non-loopback address without TLS and
// without tokens or client certificates, unless `insecure`; and tokens in clear on a non-loopback
// address even then. INVALID_ARGUMENT naming the file for a certificate or key that does not
// read, parse or match.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const std::string& listen_address, const ServerSecurity& security, TokenTable* tokens);

}  // namespace gonio::server

#endif  // GONIO_SERVER_AUTH_H_
