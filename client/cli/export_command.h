// `gonio export DB --format rgl|merl|klems|csv [--side S] -o FILE` (issue 11): flags and the run;
// client/export/ writes. commands.cpp only registers it.
#ifndef GONIO_CLIENT_EXPORT_COMMAND_H_
#define GONIO_CLIENT_EXPORT_COMMAND_H_

#include "CLI/CLI.hpp"
#include "render_command.h"

namespace gonio::client::internal {

void AddExportCommand(CLI::App* app, const SelectCommand& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_EXPORT_COMMAND_H_
