// Many jobs at once on a coordinator, as one group (a sweep id the dashboard and `gonio status`
// show): what `gonio sweep` and `gonio design --coordinator` submit.
#ifndef GONIO_CLIENT_CLI_FARM_JOBS_H_
#define GONIO_CLIENT_CLI_FARM_JOBS_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::client::internal {

// A group id: "s-" and 12 random hex digits.
std::string NewSweepId();

struct FarmJob {
  proto::Material material;
  std::string label;     // what the job is, for messages ("250" or "310.5,70")
  std::string database;  // where its database is downloaded to
};

// Submits every job of `jobs` with `plan` and group `sweep_id` at once (a job a line on stderr
// unless `quiet`), follows them with one progress bar over all their tasks, and downloads each
// database once its job has SUCCEEDED. The first failure (a refused submit, a job that ended
// otherwise, a download) is returned naming the job's label.
absl::Status RunJobsOnCoordinator(const std::string& coordinator, const proto::SamplingPlan& plan,
                                  const std::string& sweep_id, const std::vector<FarmJob>& jobs,
                                  bool quiet);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_CLI_FARM_JOBS_H_
