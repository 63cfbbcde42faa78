// `gonio delete JOB... [--json]` (issue 27): removes finished jobs and their databases from the
// coordinator (JobService.Delete; the job's owner or an admin). commands.cpp only registers it.
#ifndef GONIO_CLIENT_DELETE_COMMAND_H_
#define GONIO_CLIENT_DELETE_COMMAND_H_

#include "CLI/CLI.hpp"
#include "render_command.h"

namespace gonio::client::internal {

void AddDeleteCommand(CLI::App* app, const SelectCommand& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_DELETE_COMMAND_H_
