// `gonio index NAME [--wavelengths-nm L,...] [--json]` and `gonio index --list` (issue 28): a
// shipped optical-constant table (proto/optical_constants.h) evaluated as the tracer evaluates
// it. commands.cpp only registers it.
#ifndef GONIO_CLIENT_INDEX_COMMAND_H_
#define GONIO_CLIENT_INDEX_COMMAND_H_

#include "CLI/CLI.hpp"
#include "render_command.h"

namespace gonio::client::internal {

void AddIndexCommand(CLI::App* app, const SelectCommand& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_INDEX_COMMAND_H_
