// The CLI's --json output for values that are not proto messages (spectra, database summaries).
//
// Why a small writer and not protobuf's JSON printer (which the CLI does use for proto messages:
// status, list, workers): the spectra are compared bit for bit between a distributed and an
// embedded run, so every double is printed with %.17g, which parses back to the same double,
// and the keys are the command-line contract's exactly (wavelengths_nm, reflectance, ...), with
// no wrapper message to define for each command.
#ifndef GONIO_CLIENT_JSON_WRITER_H_
#define GONIO_CLIENT_JSON_WRITER_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace gonio::client::internal {

// %.17g; non-finite values (which JSON cannot hold) as null.
std::string JsonNumber(double v);
// Quoted, with ", \ and control characters escaped (UTF-8 passes through).
std::string JsonString(std::string_view s);
std::string JsonNumbers(const std::vector<double>& values);
std::string JsonIntegers(const std::vector<uint64_t>& values);

// An object whose members keep their insertion order.
class JsonObject {
 public:
  JsonObject& Number(std::string_view key, double v) { return Raw(key, JsonNumber(v)); }
  JsonObject& Integer(std::string_view key, int64_t v) { return Raw(key, std::to_string(v)); }
  JsonObject& String(std::string_view key, std::string_view v) { return Raw(key, JsonString(v)); }
  JsonObject& Bool(std::string_view key, bool v) { return Raw(key, v ? "true" : "false"); }
  JsonObject& Numbers(std::string_view key, const std::vector<double>& v) {
    return Raw(key, JsonNumbers(v));
  }
  // `json` must already be valid JSON.
  JsonObject& Raw(std::string_view key, std::string json) {
    members_.emplace_back(std::string(key), std::move(json));
    return *this;
  }
  std::string str() const;

 private:
  std::vector<std::pair<std::string, std::string>> members_;
};

// [a, b, ...] of already-valid JSON values.
std::string JsonArray(const std::vector<std::string>& values);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_JSON_WRITER_H_
