// The worker process's loop: register with a coordinator, lease tasks, heartbeat, trace, and
// complete (or fail) them. Used by gonio-worker and by the embedded `gonio run`.
#ifndef GONIO_WORKER_WORKER_LOOP_H_
#define GONIO_WORKER_WORKER_LOOP_H_

#include <atomic>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "grpcpp/channel.h"

namespace gonio::worker {

struct WorkerOptions {
  std::string name;  // default: hostname-pid
  int threads = 0;   // 0: all hardware threads
  // When positive, RunWorker returns OK once the coordinator has had no task for this worker for
  // this many seconds (counted from the start or from the last task, on the coordinator's "no
  // task" answers; an unreachable coordinator does not count as an empty queue). Batch schedulers
  // (Slurm) use it to give the nodes back when the queue drains.
  double exit_when_idle_seconds = 0;
};

// Runs until `stop` becomes true (checked at least every half second). Unreachable coordinators
// are retried with backoff; a task that fails to trace is reported with Fail and the loop goes
// on. Returns OK when stopped. Stopping is graceful: no new lease is taken; a task being traced
// is handed back (WorkerService.Fail with released, so it is re-queued at once without using an
// attempt); a finished result is still sent once.
absl::Status RunWorker(std::shared_ptr<grpc::Channel> channel, const WorkerOptions& options,
                       const std::atomic<bool>& stop);

}  // namespace gonio::worker

#endif  // GONIO_WORKER_WORKER_LOOP_H_
