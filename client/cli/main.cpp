// gonio: the client CLI (client/cli/commands.cpp).
#include "gonio/client/commands.h"

int main(int argc, char** argv) { return gonio::client::RunCommandLine(argc, argv); }
