// `gonio priority JOB N [--json]` (issue 13): changes a job's priority (JobService.SetPriority),
// and the parsing `gonio submit --priority` shares. commands.cpp only registers it.
#ifndef GONIO_CLIENT_PRIORITY_COMMAND_H_
#define GONIO_CLIENT_PRIORITY_COMMAND_H_

#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "render_command.h"

namespace gonio::client::internal {

void AddPriorityCommand(CLI::App* app, const SelectCommand& select);

// A priority given on the command line: an integer in [proto::kMinJobPriority,
// proto::kMaxJobPriority]; INVALID_ARGUMENT naming `flag` otherwise.
absl::StatusOr<int> ParsePriority(const std::string& flag, const std::string& text);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_PRIORITY_COMMAND_H_
