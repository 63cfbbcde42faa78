// `gonio section MATERIAL -o FILE.png|.svg [--y-um Y] [--x-um X] [--span-um S] [--width PX]`
// (issue 30): a to-scale cross-section of the material's tile (client/section/section.h).
// commands.cpp only registers it.
#ifndef GONIO_CLIENT_SECTION_COMMAND_H_
#define GONIO_CLIENT_SECTION_COMMAND_H_

#include "CLI/CLI.hpp"
#include "render_command.h"

namespace gonio::client::internal {

void AddSectionCommand(CLI::App* app, const SelectCommand& select);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_SECTION_COMMAND_H_
