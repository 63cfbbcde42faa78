#include "remote_command.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"

namespace gonio::client::internal {

// A channel after the security flags were checked (commands.cpp does that for its own commands).
absl::StatusOr<std::unique_ptr<proto::JobService::Stub>> JobStub(const RemoteFlags& f) {
  absl::StatusOr<std::shared_ptr<grpc::Channel>> c = MakeCheckedChannel(f.coordinator);
  if (!c.ok()) return absl::InvalidArgumentError(c.status().message());
  return proto::JobService::NewStub(*c);
}

absl::Status RpcResult(const grpc::Status& s, const RemoteFlags& f) {
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return absl::UnavailableError(
        absl::StrCat("coordinator at ", f.coordinator, " unavailable: ", s.error_message()));
  }
  return FromGrpc(s, "");
}

// The JSON of a proto, field names as in service.proto (what grpcurl prints).
absl::Status PrintMessageJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  if (auto s = google::protobuf::util::MessageToJsonString(m, &out, options); !s.ok()) {
    return absl::InternalError(s.ToString());
  }
  std::printf("%s\n", out.c_str());
  return absl::OkStatus();
}

void AddRemoteFlags(CLI::App* cmd, RemoteFlags* f) {
  cmd->add_option("--coordinator", f->coordinator,
                  "coordinator address (default: $GONIO_COORDINATOR, then localhost:50051)")
      ->type_name("ADDR");
  cmd->add_flag("--json", f->json, "print JSON");
}

}  // namespace gonio::client::internal
