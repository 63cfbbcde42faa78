// A job's progress as a bar with an ETA on a terminal (redrawn in place), or as one line per
// change when the stream is not a terminal (logs stay readable).
#ifndef GONIO_CLIENT_PROGRESS_H_
#define GONIO_CLIENT_PROGRESS_H_

#include <chrono>
#include <cstdio>
#include <string>

#include "gonio/service.pb.h"

namespace gonio::client::internal {

// "[#########...........]  4/9 tasks  44%  ETA 0:12"; the ETA is the coordinator's when it
// gives one (eta_seconds >= 0), else extrapolated from `elapsed_seconds`, else "?".
std::string ProgressLine(const proto::JobStatus& status, double elapsed_seconds, int width = 30);

// Not thread-safe; use from one thread.
class ProgressBar {
 public:
  explicit ProgressBar(std::FILE* out);
  void Update(const proto::JobStatus& status);
  // Ends the line (a terminal's bar stays visible). Idempotent.
  void Finish();

 private:
  std::FILE* out_;
  bool tty_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
  std::string last_key_;
};

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_PROGRESS_H_
