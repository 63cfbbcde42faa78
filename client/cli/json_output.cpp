#include "json_output.h"

#include <cstdio>

namespace gonio::client::internal {
namespace {

thread_local std::string* capture = nullptr;

}  // namespace

void EmitJson(const std::string& json) {
  if (capture != nullptr) {
    *capture += json;
    return;
  }
  std::printf("%s\n", json.c_str());
}

void SetJsonCapture(std::string* out) { capture = out; }

}  // namespace gonio::client::internal
