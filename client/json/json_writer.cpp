#include "json_writer.h"

#include <cmath>
#include <cstdio>

namespace gonio::client::internal {

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

std::string JsonArray(const std::vector<std::string>& values) {
  std::string out = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) out += ", ";
    out += values[i];
  }
  out += ']';
  return out;
}

std::string JsonNumbers(const std::vector<double>& values) {
  std::vector<std::string> parts;
  parts.reserve(values.size());
  for (double v : values) parts.push_back(JsonNumber(v));
  return JsonArray(parts);
}

std::string JsonIntegers(const std::vector<uint64_t>& values) {
  std::vector<std::string> parts;
  parts.reserve(values.size());
  for (uint64_t v : values) parts.push_back(std::to_string(v));
  return JsonArray(parts);
}

std::string JsonObject::str() const {
  std::string out = "{";
  for (size_t i = 0; i < members_.size(); ++i) {
    if (i) out += ", ";
    out += JsonString(members_[i].first);
    out += ": ";
    out += members_[i].second;
  }
  out += '}';
  return out;
}

}  // namespace gonio::client::internal
