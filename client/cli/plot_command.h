// `gonio plot DB|--job ID --theta T [--phi P] -o FILE.png|FILE.svg [--json]` (client/plot/ draws;
// this file parses flags, finds the database, prints --json). commands.cpp only wires it.
#ifndef GONIO_CLIENT_PLOT_COMMAND_H_
#define GONIO_CLIENT_PLOT_COMMAND_H_

#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace gonio::client::internal {

struct PlotFlags {
  std::string db, job, out, size, wavelengths;  // size: 1200x800, 1200x1200 with --polarization
  double theta = 0, phi = 0, step = 1;
  double floor = 0;  // --floor: the log slice's centre value; 0: from the data
  int map_grid = 64;
  bool log = false, json = false;
  bool polarization = false;  // --polarization: DoLP and AoP discs (polarimetric databases)
  std::string coordinator;    // for --job; set by the caller from the shared --coordinator
  std::string sweep;          // --sweep DIR: a sweep's readings instead of a database
  CLI::Option* theta_opt = nullptr;
};

// Adds plot's positional DB and its flags (not --coordinator) to `cmd`, storing into `flags`.
void AddPlotFlags(CLI::App* cmd, PlotFlags* flags);

// Runs the command. Checks the size and the output's extension before reading anything; --job
// fetches the database through BrdfService (Describe, then Download with its checksum verified)
// into $XDG_CACHE_HOME/gonio (else ~/.cache/gonio) as SHA256.db, reusing a cached copy whose
// checksum still matches.
absl::Status RunPlot(const PlotFlags& flags);

// A finished job's database in the cache ($XDG_CACHE_HOME/gonio, else ~/.cache/gonio, as
// SHA256.db), downloaded through BrdfService with its checksum verified when no verified copy is
// there; returns its path. Shared by the commands that take --job.
absl::StatusOr<std::string> FetchJobDatabase(const std::string& coordinator,
                                             const std::string& job);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_PLOT_COMMAND_H_
