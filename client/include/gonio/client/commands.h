// The `gonio` command line (DESIGN.md, "The command-line contract").
#ifndef GONIO_CLIENT_COMMANDS_H_
#define GONIO_CLIENT_COMMANDS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace gonio::client {

// Parses argv and runs one command. Results go to stdout, progress and logs to stderr. An error
// prints "gonio: <message>" to stderr; the exit code is 0 on success, 2 for usage and input errors
// (bad flags, materials, plans, unknown jobs), 1 for failures (unreachable coordinator, a job that
// failed, I/O).
int RunCommandLine(int argc, char** argv);

// Runs one command line (`args` without the program name; it should include --json) in this
// process and returns the JSON document it prints instead of printing it: the Python bindings'
// gonio.measure, gonio.sweep and gonio.design, whose dictionaries are therefore the CLI's. The
// command's error (a bad flag as INVALID_ARGUMENT) is returned, not printed; logging stays as the
// caller configured it.
absl::StatusOr<std::string> RunCommandForJson(const std::vector<std::string>& args);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_COMMANDS_H_
