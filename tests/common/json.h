// A tiny JSON parser for the tests that read the CLI's --json output and the dashboard's API
// (enough for them; no dependency to install).
#ifndef GONIO_TESTS_COMMON_JSON_H_
#define GONIO_TESTS_COMMON_JSON_H_

#include <map>
#include <string>
#include <vector>

namespace gonio::testing {

// A parsed JSON value.
struct Json {
  enum Type { kNull, kBool, kNumber, kString, kArray, kObject } type = kNull;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<Json> array;
  std::map<std::string, Json> object;

  bool Has(const std::string& key) const { return type == kObject && object.count(key) > 0; }
  // Throws std::runtime_error when not an object or the key is missing.
  const Json& operator[](const std::string& key) const;
  std::vector<double> Numbers() const;  // an array of numbers
};
// Throws std::runtime_error with the offset on malformed input or trailing garbage.
Json ParseJson(const std::string& text);

}  // namespace gonio::testing

#endif  // GONIO_TESTS_COMMON_JSON_H_
