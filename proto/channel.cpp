#include "gonio/proto/channel.h"

#include <arpa/inet.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/client_interceptor.h"

namespace gonio::proto {
namespace {

absl::StatusOr<std::string> ReadWhole(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": cannot read"));
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": read error"));
  return s.str();
}

// Adds `authorization: Bearer <token>` to every call of the channel. An interceptor rather than
// grpc call credentials: gRPC refuses call credentials on a plaintext channel, and a loopback
// coordinator accepts tokens without TLS.
class BearerInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string* header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->emplace("authorization", *header_);
    }
    methods->Proceed();
  }

 private:
  const std::string* header_;  // owned by the factory, which the channel keeps
};

class BearerInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerInterceptorFactory(const std::string& token)
      : header_(absl::StrCat("Bearer ", token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new BearerInterceptor(&header_);
  }

 private:
  const std::string header_;
};

}  // namespace

bool IsLoopbackAddress(const std::string& address_in) {
  std::string address = address_in;
  if (absl::StartsWith(address, "unix:") || absl::StartsWith(address, "unix-abstract:")) {
    return true;
  }
  for (const char* scheme : {"dns:///", "ipv4:", "ipv6:"}) {
    if (absl::StartsWith(address, scheme)) address = address.substr(std::string(scheme).size());
  }
  std::string host;
  if (absl::StartsWith(address, "[")) {
    const size_t end = address.find(']');
    if (end == std::string::npos) return false;
    host = address.substr(1, end - 1);
  } else {
    const size_t colon = address.rfind(':');
    host = colon == std::string::npos ? address : address.substr(0, colon);
  }
  host = absl::AsciiStrToLower(host);
  if (host == "localhost" || host == "ip6-localhost" || host == "ip6-loopback") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

absl::StatusOr<std::string> LoadToken(const ChannelSecurity& security) {
  if (!security.token_file.empty()) {
    absl::StatusOr<std::string> text = ReadWhole(security.token_file, "--token-file");
    if (!text.ok()) return text.status();
    const std::string line = text->substr(0, text->find('\n'));
    const std::string token(absl::StripAsciiWhitespace(line));
    if (token.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file ", security.token_file, ": no token on its first line"));
    }
    return token;
  }
  const char* env = std::getenv(kTokenEnv);
  if (env == nullptr) return std::string();
  return std::string(absl::StripAsciiWhitespace(env));
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeCoordinatorChannel(
    const std::string& address, const ChannelSecurity& security, grpc::ChannelArguments args) {
  absl::StatusOr<std::string> token = LoadToken(security);
  if (!token.ok()) return token.status();
  const bool tls = security.tls || !security.tls_ca.empty() || !security.tls_cert.empty() ||
                   !security.tls_key.empty();
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (tls) {
    if (security.tls_cert.empty() != security.tls_key.empty()) {
      return absl::InvalidArgumentError("--tls-cert and --tls-key: give both or neither");
    }
    grpc::SslCredentialsOptions ssl;  // empty pem_root_certs: gRPC's default (system) roots
    if (!security.tls_ca.empty()) {
      absl::StatusOr<std::string> ca = ReadWhole(security.tls_ca, "--tls-ca");
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = std::move(*ca);
    }
    if (!security.tls_cert.empty()) {
      absl::StatusOr<std::string> cert = ReadWhole(security.tls_cert, "--tls-cert");
      if (!cert.ok()) return cert.status();
      absl::StatusOr<std::string> key = ReadWhole(security.tls_key, "--tls-key");
      if (!key.ok()) return key.status();
      ssl.pem_cert_chain = std::move(*cert);
      ssl.pem_private_key = std::move(*key);
    }
    if (!security.tls_server_name.empty()) args.SetSslTargetNameOverride(security.tls_server_name);
    creds = grpc::SslCredentials(ssl);
  } else {
    if (!token->empty() && !IsLoopbackAddress(address)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "refusing to send a token in clear to ", address,
          ", which is not loopback: connect with TLS (--tls-ca FILE, or --tls for the system "
          "roots)"));
    }
    creds = grpc::InsecureChannelCredentials();
  }
  if (token->empty()) return grpc::CreateCustomChannel(address, creds, args);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<BearerInterceptorFactory>(*token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(address, creds, args,
                                                                 std::move(interceptors));
}

}  // namespace gonio::proto
