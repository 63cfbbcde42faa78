// Fields a message carries that this build's .proto files do not know (issue 27): protobuf keeps
// them through parse and serialize, so a client could pad a plan with megabytes that the
// coordinator would store and send with every lease. The coordinator refuses them at Submit.
#ifndef GONIO_PROTO_UNKNOWN_FIELDS_H_
#define GONIO_PROTO_UNKNOWN_FIELDS_H_

#include <string>

#include "absl/status/status.h"
#include "google/protobuf/message.h"

namespace gonio::proto {

// OK when neither `message` nor any message inside it carries unknown fields; otherwise
// INVALID_ARGUMENT naming the first one by path and number, e.g.
// "plan: unknown field 1000 (4 bytes): this coordinator's SamplingPlan has no such field" or
// "material.layers[2]: unknown field 77 ...". `path` is the message's own name ("plan").
absl::Status RefuseUnknownFields(const google::protobuf::Message& message, const std::string& path);

}  // namespace gonio::proto

#endif  // GONIO_PROTO_UNKNOWN_FIELDS_H_
