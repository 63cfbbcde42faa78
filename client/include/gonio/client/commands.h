// The `gonio` command line (DESIGN.md, "The command-line contract").
#ifndef GONIO_CLIENT_COMMANDS_H_
#define GONIO_CLIENT_COMMANDS_H_

namespace gonio::client {

// Parses argv and runs one command. Results go to stdout, progress and logs to stderr. An error
// prints "gonio: <message>" to stderr; the exit code is 0 on success, 2 for usage and input errors
// (bad flags, materials, plans, unknown jobs), 1 for failures (unreachable coordinator, a job that
// failed, I/O).
int RunCommandLine(int argc, char** argv);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_COMMANDS_H_
