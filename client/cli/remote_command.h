// Helpers of the remote commands that live in files of their own (logs, priority): the
// --coordinator and --json flags, a checked channel, a call's outcome, a proto as JSON.
#ifndef GONIO_CLIENT_REMOTE_COMMAND_H_
#define GONIO_CLIENT_REMOTE_COMMAND_H_

#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/client/remote.h"
#include "gonio/service.grpc.pb.h"
#include "google/protobuf/message.h"

namespace gonio::client::internal {

struct RemoteFlags {
  std::string coordinator = DefaultCoordinator();
  bool json = false;
};
void AddRemoteFlags(CLI::App* cmd, RemoteFlags* f);

// A JobService stub on a channel whose TLS and token flags were checked (INVALID_ARGUMENT when
// they cannot be used).
absl::StatusOr<std::unique_ptr<proto::JobService::Stub>> JobStub(const RemoteFlags& f);
// A call's outcome: UNAVAILABLE names the coordinator's address, anything else keeps the
// server's code and message.
absl::Status RpcResult(const grpc::Status& s, const RemoteFlags& f);
// Protobuf's JSON, field names as in service.proto (what grpcurl prints), on stdout.
absl::Status PrintMessageJson(const google::protobuf::Message& m);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_REMOTE_COMMAND_H_
