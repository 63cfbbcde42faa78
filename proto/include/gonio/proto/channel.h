// Channels to a coordinator with the security it asks for: TLS (the coordinator's CA from a file,
// or the system roots; a client certificate for mutual TLS) and a bearer token sent with every
// call as the metadata `authorization: Bearer <token>`. Shared by the gonio CLI and gonio-worker
// so both speak to a secured coordinator the same way.
#ifndef GONIO_PROTO_CHANNEL_H_
#define GONIO_PROTO_CHANNEL_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/channel.h"
#include "grpcpp/support/channel_arguments.h"

namespace gonio::proto {

// What a client or worker was told about the coordinator's security (flags and environment).
struct ChannelSecurity {
  bool tls = false;             // TLS, trusting the system roots unless tls_ca is set
  std::string tls_ca;           // PEM file of the CA that signed the coordinator's certificate
  std::string tls_cert;         // PEM client certificate chain (mutual TLS), with tls_key
  std::string tls_key;          // PEM private key of tls_cert
  std::string tls_server_name;  // name to expect in the coordinator's certificate (default: host)
  std::string token_file;       // a file whose first line is the token; empty: $GONIO_TOKEN
};

// The environment variable that holds a token when no token file is given.
inline constexpr char kTokenEnv[] = "GONIO_TOKEN";

// True when `address` ("host:port", "[v6]:port", "unix:path") names this machine only:
// localhost, 127.0.0.0/8, ::1, or a unix socket.
bool IsLoopbackAddress(const std::string& address);

// The token of `security`: the first line of token_file (trimmed), else $GONIO_TOKEN, else empty.
// INVALID_ARGUMENT naming the file when it cannot be read or holds no token.
absl::StatusOr<std::string> LoadToken(const ChannelSecurity& security);

// A channel to `address` with `args`. TLS when security.tls or any tls_* file is set (the files are
// read now; a missing or unreadable one is INVALID_ARGUMENT naming it); plaintext otherwise. The
// token, when there is one, goes with every call. A token is never sent in clear to an address
// that is not loopback: that is FAILED_PRECONDITION, asking for TLS. Thread-safe.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeCoordinatorChannel(
    const std::string& address, const ChannelSecurity& security, grpc::ChannelArguments args);

}  // namespace gonio::proto

#endif  // GONIO_PROTO_CHANNEL_H_
