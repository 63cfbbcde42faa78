// `gonio sweep MATERIAL --set 'FIELD=V1,V2,...' [--set ...] [sampling flags] -o DIR [--json]`
// (issue 29 item 2): one run per variant of client/sweep's grid (gonio::sweep), embedded or as
// jobs on a coordinator, each database measured with client/instruments; DIR/sweep.json and
// DIR/sweep.csv. commands.cpp only registers it.
#ifndef GONIO_CLIENT_SWEEP_COMMAND_H_
#define GONIO_CLIENT_SWEEP_COMMAND_H_

#include <functional>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"

namespace gonio::client::internal {

// Adds the `sweep` subcommand to `app` (the SelectCommand contract of AddFitCommand).
void AddSweepCommand(CLI::App* app,
                     const std::function<void(std::function<absl::Status()>)>& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_SWEEP_COMMAND_H_
