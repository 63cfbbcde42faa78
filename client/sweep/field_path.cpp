#include "gonio/sweep/field_path.h"

#include <algorithm>
#include <cctype>
#include <string_view>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "gonio/proto/edit_distance.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/message.h"

namespace gonio::sweep {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

absl::Status Invalid(absl::string_view path, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", what));
}

// The three field names of `d` nearest to `name`, each as a full path after `prefix`.
std::string Nearest(const Descriptor* d, absl::string_view name, const std::string& prefix) {
  std::vector<std::pair<size_t, std::string>> by_distance;
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    std::string full = absl::StrCat(prefix, f->name(), f->is_repeated() ? "[0]" : "");
    by_distance.push_back(
        {proto::EditDistance(std::string_view(name.data(), name.size()), f->name()),
         std::move(full)});
  }
  std::stable_sort(by_distance.begin(), by_distance.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> names;
  for (size_t i = 0; i < by_distance.size() && i < 3; ++i) names.push_back(by_distance[i].second);
  return absl::StrJoin(names, ", ");
}

struct Segment {
  std::string name;
  int index = -1;  // -1: none given
};

// The path's dots and brackets are split here by hand: protobuf's C++ library has no parser for
// paths with repeated-field indices (google::protobuf::util::FieldMaskUtil's paths name fields
// only), so only this syntax is ours; every name is resolved by the descriptors' reflection.
absl::StatusOr<std::vector<Segment>> ParsePath(absl::string_view path) {
  if (path.empty()) return Invalid("FIELD", "empty path");
  std::vector<Segment> out;
  for (absl::string_view part : absl::StrSplit(path, '.')) {
    Segment s;
    const size_t open = part.find('[');
    if (open != absl::string_view::npos) {
      if (part.back() != ']' ||
          !absl::SimpleAtoi(part.substr(open + 1, part.size() - open - 2), &s.index) ||
          s.index < 0) {
        return Invalid(path, absl::StrCat("'", part, "' is not NAME or NAME[INDEX]"));
      }
      part = part.substr(0, open);
    }
    if (part.empty()) return Invalid(path, "an empty field name");
    s.name = std::string(part);
    out.push_back(std::move(s));
  }
  return out;
}

// Walks to the last segment's field, creating messages on the way when `mutate`. Returns the
// message that holds the field, the field, and its index (-1 unless repeated).
struct Target {
  Message* message = nullptr;
  const FieldDescriptor* field = nullptr;
  int index = -1;
};

absl::StatusOr<Target> Resolve(Message* root, absl::string_view path, bool mutate) {
  absl::StatusOr<std::vector<Segment>> segments = ParsePath(path);
  if (!segments.ok()) return segments.status();
  Message* m = root;
  std::string prefix;
  for (size_t i = 0; i < segments->size(); ++i) {
    const Segment& s = (*segments)[i];
    const Descriptor* d = m->GetDescriptor();
    const FieldDescriptor* f = d->FindFieldByName(s.name);
    const std::string here = absl::StrCat(prefix, s.name);
    if (f == nullptr) {
      return Invalid(path, absl::StrCat("no field '", s.name, "' in ", d->name(),
                                        "; nearest: ", Nearest(d, s.name, prefix)));
    }
    const Reflection* r = m->GetReflection();
    const bool last = i + 1 == segments->size();
    if (f->is_repeated()) {
      if (s.index < 0) {
        return Invalid(path, absl::StrCat(here, " is repeated: give an index, e.g. ", here, "[0]"));
      }
      if (s.index >= r->FieldSize(*m, f)) {
        return Invalid(
            path, absl::StrCat(here, "[", s.index, "]: the material has ", r->FieldSize(*m, f), " ",
                               s.name, " (a sweep changes values, not the structure)"));
      }
    } else if (s.index >= 0) {
      return Invalid(path, absl::StrCat(here, " is not repeated: no index"));
    }
    if (last) {
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        return Invalid(path, absl::StrCat(here, " is a message (", f->message_type()->name(),
                                          "); name one of its fields: ",
                                          Nearest(f->message_type(), "", here + ".")));
      }
      return Target{m, f, f->is_repeated() ? s.index : -1};
    }
    if (f->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) {
      return Invalid(path, absl::StrCat(here, " is a ", f->type_name(), ", not a message"));
    }
    if (f->is_repeated()) {
      m = r->MutableRepeatedMessage(m, f, s.index);
    } else {
      if (!mutate && !r->HasField(*m, f)) {
        return absl::NotFoundError(absl::StrCat(path, ": ", here, " is not set"));
      }
      m = r->MutableMessage(m, f);
    }
    prefix = absl::StrCat(here, s.index >= 0 ? absl::StrCat("[", s.index, "]") : "", ".");
  }
  return Target{};
}

}  // namespace

absl::Status SetField(proto::Material* material, absl::string_view path, absl::string_view text) {
  absl::StatusOr<Target> t = Resolve(material, path, true);
  if (!t.ok()) return t.status();
  Message* m = t->message;
  const FieldDescriptor* f = t->field;
  const Reflection* r = m->GetReflection();
  const bool rep = t->index >= 0;
  const absl::string_view v = absl::StripAsciiWhitespace(text);
  auto not_a = [&](absl::string_view kind) {
    return Invalid(path, absl::StrCat("'", v, "' is not ", kind, " (", f->type_name(), ")"));
  };
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT: {
      double x;
      if (!absl::SimpleAtod(v, &x)) return not_a("a number");
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
        rep ? r->SetRepeatedDouble(m, f, t->index, x) : r->SetDouble(m, f, x);
      } else {
        rep ? r->SetRepeatedFloat(m, f, t->index, float(x)) : r->SetFloat(m, f, float(x));
      }
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64: {
      int64_t x;
      if (!absl::SimpleAtoi(v, &x)) return not_a("an integer");
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_INT32) {
        if (x < INT32_MIN || x > INT32_MAX) return not_a("a 32-bit integer");
        rep ? r->SetRepeatedInt32(m, f, t->index, int32_t(x)) : r->SetInt32(m, f, int32_t(x));
      } else {
        rep ? r->SetRepeatedInt64(m, f, t->index, x) : r->SetInt64(m, f, x);
      }
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64: {
      uint64_t x;
      if (!absl::SimpleAtoi(v, &x)) return not_a("a non-negative integer");
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_UINT32) {
        if (x > UINT32_MAX) return not_a("a 32-bit unsigned integer");
        rep ? r->SetRepeatedUInt32(m, f, t->index, uint32_t(x)) : r->SetUInt32(m, f, uint32_t(x));
      } else {
        rep ? r->SetRepeatedUInt64(m, f, t->index, x) : r->SetUInt64(m, f, x);
      }
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_BOOL: {
      bool x;
      if (!absl::SimpleAtob(v, &x)) return not_a("true or false");
      rep ? r->SetRepeatedBool(m, f, t->index, x) : r->SetBool(m, f, x);
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_ENUM: {
      const google::protobuf::EnumValueDescriptor* e =
          f->enum_type()->FindValueByName(std::string(v));
      if (e == nullptr) {
        std::vector<std::string> names;
        for (int i = 0; i < f->enum_type()->value_count(); ++i) {
          names.push_back(f->enum_type()->value(i)->name());
        }
        return Invalid(path, absl::StrCat("'", v, "' is not one of ", absl::StrJoin(names, ", ")));
      }
      rep ? r->SetRepeatedEnum(m, f, t->index, e) : r->SetEnum(m, f, e);
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_STRING:
      rep ? r->SetRepeatedString(m, f, t->index, std::string(v))
          : r->SetString(m, f, std::string(v));
      return absl::OkStatus();
    case FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return Invalid(path, "not a value field");
}

absl::StatusOr<double> GetNumber(const proto::Material& material, absl::string_view path) {
  proto::Material copy = material;
  absl::StatusOr<Target> t = Resolve(&copy, path, false);
  if (!t.ok()) return t.status();
  const Message& m = *t->message;
  const FieldDescriptor* f = t->field;
  const Reflection* r = m.GetReflection();
  const int i = t->index;
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return i >= 0 ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return i >= 0 ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f);
    case FieldDescriptor::CPPTYPE_INT32:
      return i >= 0 ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f);
    case FieldDescriptor::CPPTYPE_INT64:
      return double(i >= 0 ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f));
    case FieldDescriptor::CPPTYPE_UINT32:
      return i >= 0 ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f);
    case FieldDescriptor::CPPTYPE_UINT64:
      return double(i >= 0 ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f));
    case FieldDescriptor::CPPTYPE_BOOL:
      return (i >= 0 ? r->GetRepeatedBool(m, f, i) : r->GetBool(m, f)) ? 1.0 : 0.0;
    default:
      return Invalid(path, absl::StrCat("a ", f->type_name(), " field is not a number"));
  }
}

}  // namespace gonio::sweep
