// The embedded mode of `gonio run`: a coordinator and a worker inside this process, no setup.
#ifndef GONIO_CLIENT_EMBEDDED_H_
#define GONIO_CLIENT_EMBEDDED_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "gonio/client/remote.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::client {

struct EmbeddedResult {
  proto::JobStatus status;  // final, SUCCEEDED
  uint64_t bytes = 0;       // of the database written to out_path
  std::string sha256;
};

// Runs one job start to finish and writes its BRDF database to `out_path`. It starts a
// server::CoordinatorServer with no listening port and a temporary data directory, runs
// worker::RunWorker with `threads` threads (0: all) on its in-process channel, submits through
// JobService, follows the job (calling `progress`, which may be empty, on this thread), and
// downloads the database through BrdfService.Download with its checksum verified. The service code
// path is the distributed one, so the database equals that of a distributed run of the same
// material and plan byte for byte. Everything started is stopped and the temporary directory
// removed before returning, on error too. A job that does not succeed is an error carrying the
// job's own error message (INVALID_ARGUMENT naming the field for bad input).
absl::StatusOr<EmbeddedResult> RunEmbedded(const proto::Material& material,
                                           const proto::SamplingPlan& plan,
                                           const std::string& out_path, int threads,
                                           const JobCallback& progress);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_EMBEDDED_H_
