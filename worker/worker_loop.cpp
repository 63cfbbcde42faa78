#include "gonio/worker/worker_loop.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/worker/tracer.h"
#include "grpcpp/grpcpp.h"
#include "spdlog/spdlog.h"

namespace gonio::worker {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kCallSeconds = 10.0;
constexpr double kCompleteSeconds = 120.0;  // a big tree over a slow link
// Issue 27: backoff up to 10 s (and the channel's own up to 5 s) had workers come back 23-33 s
// after a 5 s coordinator outage. At most 0.5 s between tries (and 0.5 s in the channel,
// worker/main.cpp) brings every worker back within 2 s; a refused connection costs the
// coordinator's host next to nothing, even from a thousand workers.
constexpr double kMinBackoff = 0.25, kMaxBackoff = 0.5;
constexpr double kStopPollSeconds = 0.1;
constexpr double kHandBackSeconds = 5.0;

void SetDeadline(grpc::ClientContext& ctx, double seconds) {
  ctx.set_deadline(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
}

// Sleeps up to `seconds`, waking early when stop is set. Returns false when stopped.
bool SleepUnlessStopped(double seconds, const std::atomic<bool>& stop) {
  const Clock::time_point end =
      Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  while (!stop.load()) {
    const Clock::time_point now = Clock::now();
    if (now >= end) return true;
    std::this_thread::sleep_for(std::min<Clock::duration>(
        end - now, std::chrono::milliseconds(int(kStopPollSeconds * 1000))));
  }
  return false;
}

// The coordinator is away or going: UNAVAILABLE, a deadline, or CANCELLED, which is what a call
// in flight gets when a coordinator draining on SIGTERM runs out of time (issue 13, B4); the
// worker never cancels its own calls.
bool Unreachable(const grpc::Status& s) {
  return s.error_code() == grpc::StatusCode::UNAVAILABLE ||
         s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
         s.error_code() == grpc::StatusCode::CANCELLED;
}

std::string DefaultName() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  return absl::StrCat(host[0] ? host : "worker", "-", getpid());
}

// Keeps the lease of one task alive from its own thread until Stop; clears keep_going when the
// coordinator says the lease is gone.
class LeaseKeeper {
 public:
  LeaseKeeper(proto::WorkerService::Stub* stub, std::string worker_id, std::string lease_id,
              double interval_seconds)
      : stub_(stub),
        worker_id_(std::move(worker_id)),
        lease_id_(std::move(lease_id)),
        interval_(std::max(0.05, interval_seconds)) {
    thread_ = std::thread([this] { Run(); });
  }
  ~LeaseKeeper() { Stop(); }
  void Stop() {
    {
      std::lock_guard lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  bool keep_going() const { return keep_going_.load(); }

 private:
  void Run() {
    std::unique_lock lock(mu_);
    while (!done_) {
      cv_.wait_for(lock, std::chrono::duration<double>(interval_), [this] { return done_; });
      if (done_) break;
      lock.unlock();
      grpc::ClientContext ctx;
      SetDeadline(ctx, std::min(kCallSeconds, interval_ * 2));
      proto::HeartbeatRequest req;
      req.set_worker_id(worker_id_);
      req.set_lease_id(lease_id_);
      proto::HeartbeatResponse resp;
      const grpc::Status s = stub_->Heartbeat(&ctx, req, &resp);
      if (s.ok() && !resp.keep_going()) {
        spdlog::warn("lease {} is gone (expired or job ended); abandoning the task", lease_id_);
        keep_going_ = false;
      } else if (!s.ok() && !Unreachable(s)) {
        spdlog::warn("heartbeat rejected: {}; abandoning the task", s.error_message());
        keep_going_ = false;
      }
      // Unreachable: keep tracing; the coordinator may be back before the lease runs out.
      lock.lock();
      if (!keep_going_) break;
    }
  }

  proto::WorkerService::Stub* stub_;
  const std::string worker_id_, lease_id_;
  const double interval_;
  std::atomic<bool> keep_going_{true};
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

class Worker {
 public:
  Worker(std::shared_ptr<grpc::Channel> channel, const WorkerOptions& options,
         const std::atomic<bool>& stop)
      : stub_(proto::WorkerService::NewStub(channel)), options_(options), stop_(stop) {
    if (options_.name.empty()) options_.name = DefaultName();
    threads_ = options_.threads > 0 ? options_.threads
                                    : std::max(1, int(std::thread::hardware_concurrency()));
  }

  absl::Status Run() {
    while (!stop_.load()) {
      if (worker_id_.empty() && !Register()) continue;
      grpc::ClientContext ctx;
      SetDeadline(ctx, kCallSeconds);
      proto::LeaseRequest req;
      req.set_worker_id(worker_id_);
      proto::LeaseResponse resp;
      const grpc::Status s = stub_->Lease(&ctx, req, &resp);
      if (!s.ok()) {
        if (s.error_code() == grpc::StatusCode::NOT_FOUND) {
          Reachable();
          spdlog::warn("coordinator does not know worker {}; registering again", worker_id_);
          worker_id_.clear();
        } else {
          Backoff(s);
        }
        continue;
      }
      Reachable();
      if (!resp.has_task()) {
        if (options_.exit_when_idle_seconds > 0 &&
            std::chrono::duration<double>(Clock::now() - last_task_).count() >=
                options_.exit_when_idle_seconds) {
          spdlog::info("worker {}: no task for {} s; exiting (--exit-when-idle)", options_.name,
                       options_.exit_when_idle_seconds);
          return absl::OkStatus();
        }
        SleepUnlessStopped(std::clamp(resp.retry_after_seconds(), 0.05, 30.0), stop_);
        continue;
      }
      RunTask(resp.task());
      last_task_ = Clock::now();
    }
    spdlog::info("worker {} stopping", options_.name);
    return absl::OkStatus();
  }

 private:
  bool Register() {
    grpc::ClientContext ctx;
    SetDeadline(ctx, kCallSeconds);
    proto::RegisterRequest req;
    req.set_name(options_.name);
    req.set_threads(static_cast<uint32_t>(threads_));
    proto::RegisterResponse resp;
    const grpc::Status s = stub_->Register(&ctx, req, &resp);
    if (!s.ok()) {
      Backoff(s);
      return false;
    }
    Reachable();
    worker_id_ = resp.worker_id();
    heartbeat_seconds_ = resp.heartbeat_seconds() > 0 ? resp.heartbeat_seconds() : 10.0;
    spdlog::info("registered as {} ('{}', {} threads)", worker_id_, options_.name, threads_);
    return true;
  }

  // Logs once per outage, then waits with exponential backoff.
  void Backoff(const grpc::Status& s) {
    if (!in_outage_) {
      spdlog::warn("coordinator unreachable or refusing ({}); retrying", s.error_message());
      in_outage_ = true;
      backoff_ = kMinBackoff;
    }
    SleepUnlessStopped(backoff_, stop_);
    backoff_ = std::min(kMaxBackoff, backoff_ * 2);
  }
  void Reachable() {
    if (in_outage_) spdlog::info("coordinator reachable again");
    in_outage_ = false;
  }

  void RunTask(const proto::Task& task) {
    if (task.end_ray() > 0) {
      spdlog::info("task {}/{} (theta {}, phi {}): rays {} to {} of its rounds", task.job_id(),
                   task.task_index(), task.incident().theta_deg(), task.incident().phi_deg(),
                   task.first_ray(), task.end_ray());
    } else {
      spdlog::info("task {}/{} (theta {}, phi {}): {} rays", task.job_id(), task.task_index(),
                   task.incident().theta_deg(), task.incident().phi_deg(), task.plan().rays());
    }
    // A piece of a target-error round (issue 31 item 2) comes back as a RoundPiece, in a
    // CaptureTree's place; either way the request's result.
    absl::StatusOr<proto::CompleteRequest> tree;
    bool abandoned = false;
    bool keeper_alive = true;
    {
      LeaseKeeper keeper(stub_.get(), worker_id_, task.lease_id(), heartbeat_seconds_);
      TraceOptions trace;
      trace.threads = threads_;
      trace.progress = [&](double) {
        if (!keeper.keep_going() || stop_.load()) {
          abandoned = true;
          return false;
        }
        return true;
      };
      tree = [&]() -> absl::StatusOr<proto::CompleteRequest> {
        proto::CompleteRequest req;
        if (task.end_ray() > 0) {
          absl::StatusOr<proto::RoundPiece> piece =
              TracePiece(task.material(), task.plan(), task.task_index(), task.incident(),
                         task.first_ray(), task.end_ray(), trace);
          if (!piece.ok()) return piece.status();
          *req.mutable_piece() = *std::move(piece);
        } else {
          absl::StatusOr<proto::CaptureTree> whole =
              TraceTask(task.material(), task.plan(), task.task_index(), task.incident(), trace);
          if (!whole.ok()) return whole.status();
          *req.mutable_tree() = *std::move(whole);
        }
        return req;
      }();
      keeper_alive = keeper.keep_going();
      abandoned = abandoned || !keeper_alive;
      if (!abandoned && tree.ok()) {
        // The keeper goes on heartbeating while the result is sent (and sent again), so the
        // lease stays alive however long the coordinator takes to answer (issue 13, B5).
        Complete(task, *std::move(tree));
        return;
      }
      keeper.Stop();
    }
    if (abandoned) {
      if (stop_.load() && keeper_alive) {
        // Leaving (SIGTERM from systemd, Slurm or Kubernetes): hand the task back so it is
        // re-queued now rather than when its lease runs out; the attempt does not count.
        HandBack(task);
        return;
      }
      // Lease gone: someone else has (or will have) the task.
      spdlog::info("task {}/{} abandoned", task.job_id(), task.task_index());
      return;
    }
    {
      spdlog::warn("task {}/{} failed: {}", task.job_id(), task.task_index(),
                   tree.status().ToString());
      Fail(task, std::string(tree.status().message()));
    }
  }

  // Issue 13, B4/B5: a finished result is kept and sent again, with backoff, until the
  // coordinator answers it: through an outage (UNAVAILABLE, DEADLINE_EXCEEDED) and a coordinator
  // draining on SIGTERM (CANCELLED); the coordinator gives live leases their downtime back, so
  // the result still counts when it returns. Stopping ourselves, we keep trying for a few seconds.
  void Complete(const proto::Task& task, proto::CompleteRequest req) {
    req.set_worker_id(worker_id_);
    req.set_lease_id(task.lease_id());
    const proto::CaptureTree& tree = req.tree();
    std::optional<Clock::time_point> stop_by;
    for (;;) {
      if (stop_.load() && !stop_by) {
        stop_by = Clock::now() + std::chrono::milliseconds(int64_t(kHandBackSeconds * 1000));
      }
      grpc::ClientContext ctx;
      SetDeadline(ctx, stop_by ? kHandBackSeconds : kCompleteSeconds);
      proto::CompleteResponse resp;
      const grpc::Status s = stub_->Complete(&ctx, req, &resp);
      if (s.ok()) {
        Reachable();
        if (resp.accepted()) {
          spdlog::info("task {}/{} done: {} records, {:.2f} s", task.job_id(), task.task_index(),
                       tree.records_size(),
                       req.has_piece() ? req.piece().trace_seconds() : tree.trace_seconds());
        } else {
          spdlog::info("task {}/{}: completion not accepted (late, duplicate or invalid)",
                       task.job_id(), task.task_index());
        }
        return;
      }
      const bool retry = Unreachable(s);
      if (!retry || (stop_by && Clock::now() >= *stop_by)) {
        spdlog::warn("task {}/{}: completion failed: {}", task.job_id(), task.task_index(),
                     s.error_message());
        if (s.error_code() == grpc::StatusCode::NOT_FOUND) worker_id_.clear();
        return;
      }
      if (stop_by) {
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
      } else {
        Backoff(s);
      }
    }
  }

  // One call with a short deadline, stop or not: the process is on its way out.
  void HandBack(const proto::Task& task) {
    grpc::ClientContext ctx;
    SetDeadline(ctx, kHandBackSeconds);
    proto::FailRequest req;
    req.set_worker_id(worker_id_);
    req.set_lease_id(task.lease_id());
    req.set_reason(absl::StrCat("worker ", options_.name, " stopping"));
    req.set_released(true);
    proto::FailResponse resp;
    const grpc::Status s = stub_->Fail(&ctx, req, &resp);
    if (s.ok()) {
      spdlog::info("task {}/{} handed back: worker stopping", task.job_id(), task.task_index());
    } else {
      spdlog::warn("task {}/{}: could not hand back ({}); its lease will expire", task.job_id(),
                   task.task_index(), s.error_message());
    }
  }

  void Fail(const proto::Task& task, const std::string& reason) {
    for (int attempt = 0; !stop_.load() && attempt < 5; ++attempt) {
      grpc::ClientContext ctx;
      SetDeadline(ctx, kCallSeconds);
      proto::FailRequest req;
      req.set_worker_id(worker_id_);
      req.set_lease_id(task.lease_id());
      req.set_reason(reason);
      proto::FailResponse resp;
      const grpc::Status s = stub_->Fail(&ctx, req, &resp);
      if (s.ok() || !Unreachable(s)) {
        if (s.error_code() == grpc::StatusCode::NOT_FOUND) worker_id_.clear();
        return;
      }
      Backoff(s);
    }
  }

  std::unique_ptr<proto::WorkerService::Stub> stub_;
  WorkerOptions options_;
  const std::atomic<bool>& stop_;
  int threads_ = 1;
  std::string worker_id_;
  double heartbeat_seconds_ = 10.0;
  bool in_outage_ = false;
  double backoff_ = kMinBackoff;
  Clock::time_point last_task_ = Clock::now();  // start, or the end of the last task
};

}  // namespace

absl::Status RunWorker(std::shared_ptr<grpc::Channel> channel, const WorkerOptions& options,
                       const std::atomic<bool>& stop) {
  if (channel == nullptr) return absl::InvalidArgumentError("channel: must be set");
  Worker worker(std::move(channel), options, stop);
  return worker.Run();
}

}  // namespace gonio::worker
