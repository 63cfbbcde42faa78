// `gonio logs JOB [TASK] [--json]` (issue 13): each task's attempts from JobService.GetJobLogs.
// commands.cpp only registers it.
#ifndef GONIO_CLIENT_LOGS_COMMAND_H_
#define GONIO_CLIENT_LOGS_COMMAND_H_

#include "CLI/CLI.hpp"
#include "render_command.h"

namespace gonio::client::internal {

void AddLogsCommand(CLI::App* app, const SelectCommand& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_LOGS_COMMAND_H_
