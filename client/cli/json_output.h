// Where a command's --json document goes: stdout, or the string of an in-process caller
// (RunCommandForJson, which the Python bindings' gonio.measure, gonio.sweep and gonio.design use,
// so their dictionaries are the CLI's JSON by construction).
#ifndef GONIO_CLIENT_JSON_OUTPUT_H_
#define GONIO_CLIENT_JSON_OUTPUT_H_

#include <string>

namespace gonio::client::internal {

// Prints `json` and a newline to stdout, or appends it to the capture SetJsonCapture set.
void EmitJson(const std::string& json);
// The capture for this thread (nullptr: stdout again).
void SetJsonCapture(std::string* out);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_JSON_OUTPUT_H_
