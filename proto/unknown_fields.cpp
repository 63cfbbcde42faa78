#include "gonio/proto/unknown_fields.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/unknown_field_set.h"

namespace gonio::proto {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;
using google::protobuf::UnknownFieldSet;

// Bytes an unknown field took on the wire (its payload, for the message).
size_t PayloadBytes(const google::protobuf::UnknownField& f) {
  switch (f.type()) {
    case google::protobuf::UnknownField::TYPE_LENGTH_DELIMITED:
      return f.length_delimited().size();
    case google::protobuf::UnknownField::TYPE_GROUP:
      return f.group().SpaceUsedExcludingSelf();
    case google::protobuf::UnknownField::TYPE_FIXED32:
      return 4;
    default:
      return 8;
  }
}

}  // namespace

absl::Status RefuseUnknownFields(const Message& message, const std::string& path) {
  const Reflection* r = message.GetReflection();
  const UnknownFieldSet& unknown = r->GetUnknownFields(message);
  if (!unknown.empty()) {
    const google::protobuf::UnknownField& f = unknown.field(0);
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": unknown field ", f.number(), " (", PayloadBytes(f),
                     " bytes): this coordinator's ", message.GetDescriptor()->name(),
                     " has no such field; unknown fields are refused, not stored"));
  }
  std::vector<const FieldDescriptor*> fields;
  r->ListFields(message, &fields);
  for (const FieldDescriptor* fd : fields) {
    if (fd->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) continue;
    const std::string sub = absl::StrCat(path, ".", fd->name());
    if (fd->is_repeated()) {
      for (int i = 0; i < r->FieldSize(message, fd); ++i) {
        if (absl::Status s = RefuseUnknownFields(r->GetRepeatedMessage(message, fd, i),
                                                 absl::StrCat(sub, "[", i, "]"));
            !s.ok()) {
          return s;
        }
      }
    } else if (absl::Status s = RefuseUnknownFields(r->GetMessage(message, fd), sub); !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

}  // namespace gonio::proto
