// `gonio design MATERIAL --vary 'FIELD=LO:HI' [--vary ...] --target-db DB [--json]` (issue 29
// item 3): client/design's minimisation (gonio::design) with every evaluation an embedded run.
// commands.cpp only registers it.
#ifndef GONIO_CLIENT_DESIGN_COMMAND_H_
#define GONIO_CLIENT_DESIGN_COMMAND_H_

#include <functional>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"

namespace gonio::client::internal {

// Adds the `design` subcommand to `app` (the SelectCommand contract of AddFitCommand).
void AddDesignCommand(CLI::App* app,
                      const std::function<void(std::function<absl::Status()>)>& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_DESIGN_COMMAND_H_
