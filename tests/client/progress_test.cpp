// The progress line of `gonio watch` and `gonio run` (client/cli/progress.h).
#include "progress.h"

#include <gtest/gtest.h>

#include <string>

namespace gonio::client::internal {
namespace {

proto::JobStatus Job(proto::JobState state, uint32_t done, uint32_t total) {
  proto::JobStatus s;
  s.set_state(state);
  s.set_tasks_done(done);
  s.set_tasks_total(total);
  s.set_eta_seconds(-1);
  return s;
}

// Issue 30: a job that ran 7 minutes is "done in 7:00" even when the watch saw only its last 50
// seconds -- the coordinator's stamps, not the watch's own clock; without stamps, the watch's.
TEST(ProgressLine, DoneInIsTheJobsOwnTime) {
  proto::JobStatus s = Job(proto::SUCCEEDED, 18, 18);
  s.set_created_unix_ms(1'000'000);
  s.set_updated_unix_ms(1'000'000 + 7 * 60 * 1000);
  const std::string line = ProgressLine(s, 50.0);
  EXPECT_NE(line.find("done in 7:00"), std::string::npos) << line;
  EXPECT_NE(line.find("18/18 tasks 100%"), std::string::npos) << line;
  const std::string unstamped = ProgressLine(Job(proto::SUCCEEDED, 3, 3), 50.0);
  EXPECT_NE(unstamped.find("done in 0:50"), std::string::npos) << unstamped;
}

TEST(ProgressLine, EtaFromTheCoordinatorOrTheRate) {
  proto::JobStatus s = Job(proto::RUNNING, 5, 10);
  s.set_eta_seconds(125);
  EXPECT_NE(ProgressLine(s, 10.0).find("ETA 2:05"), std::string::npos);
  s.set_eta_seconds(-1);
  EXPECT_NE(ProgressLine(s, 10.0).find("ETA 0:10"), std::string::npos);  // 10 s for 5 of 10
}

}  // namespace
}  // namespace gonio::client::internal
