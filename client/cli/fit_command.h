// `gonio fit DB --model beckmann|ggx [--json]` (issue 11): the analytic fit of client/fit/
// (gonio::fit) to a database, printed as a table or as JSON. commands.cpp only registers it.
#ifndef GONIO_CLIENT_FIT_COMMAND_H_
#define GONIO_CLIENT_FIT_COMMAND_H_

#include <functional>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"

namespace gonio::client::internal {

// Adds the `fit` subcommand to `app`; when it is chosen, `select` is called with the function
// that runs it (the same contract as AddRenderCommand's SelectCommand).
void AddFitCommand(CLI::App* app, const std::function<void(std::function<absl::Status()>)>& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_FIT_COMMAND_H_
