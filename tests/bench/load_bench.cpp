// Load on the coordinator (issue 13, "Load"): while 4 gonio-worker processes run a job, 100
// concurrent clients poll its status and 50 Watch streams stay open on it. Two polling phases:
// first 100 real `gonio status JOB --json` processes, each spawned again as soon as it exits
// (latency: the process's wall time, start-up included), then 100 separate gRPC channels in this
// process calling JobService.Get in a loop (latency: the call alone). Then the job is cancelled
// and every Watch stream must end with the job's CANCELLED state.
//
// Counts errors -- a status process that fails or prints no state, a Get that fails, a Watch
// stream that breaks or ends before the job does -- and exits 1 when there is any (2 when the
// setup itself fails). Prints p50/p99/max latency of both phases and the coordinator's thread
// count and resident memory (from /proc, peak over the load and at the end).
//
//   cmake --build BUILD --target load_bench gonio gonio-coordinator gonio-worker
//   BUILD/bin/load_bench [--pollers 100] [--watchers 50] [--workers 4] [--seconds 20]
//                        [--coordinator-flag FLAG]...   (passed to gonio-coordinator)
// The test suite runs it briefly (LoadBench.ZeroErrors, --seconds 8).
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "process.h"

extern char** environ;

namespace {

using namespace gonio;
using Clock = std::chrono::steady_clock;
using test_common::BackgroundProcess;
using test_common::BinaryPath;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

struct Options {
  int pollers = 100, watchers = 50, workers = 4;
  double seconds = 20;                         // per polling phase
  std::vector<std::string> coordinator_flags;  // --coordinator-flag, e.g. --max-watch-streams=10
};

// Error counting with the first few messages kept for the report.
class Errors {
 public:
  void Add(const std::string& what) {
    std::lock_guard lock(mu_);
    if (++count_ <= 10) first_.push_back(what);
  }
  int count() const {
    std::lock_guard lock(mu_);
    return count_;
  }
  void Print() const {
    std::lock_guard lock(mu_);
    for (const std::string& e : first_) std::printf("  error: %s\n", e.c_str());
    if (count_ > int(first_.size()))
      std::printf("  ... and %d more\n", count_ - int(first_.size()));
  }

 private:
  mutable std::mutex mu_;
  int count_ = 0;
  std::vector<std::string> first_;
};

struct ProcStatus {
  long threads = -1, rss_kb = -1;
};
ProcStatus ReadProcStatus(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  ProcStatus s;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Threads:", 0) == 0) s.threads = std::stol(line.substr(8));
    if (line.rfind("VmRSS:", 0) == 0) s.rss_kb = std::stol(line.substr(6));
  }
  return s;
}

// Runs argv to completion with stdout into `out_path` (stderr beside it); the exit code, or -1.
int Spawn(const std::vector<std::string>& argv, const std::string& out_path) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, (out_path + ".err").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Latencies {
  std::mutex mu;
  std::vector<double> ms;
  void Add(const std::vector<double>& v) {
    std::lock_guard lock(mu);
    ms.insert(ms.end(), v.begin(), v.end());
  }
  void Print(const char* what) {
    std::sort(ms.begin(), ms.end());
    auto at = [&](double q) { return ms.empty() ? 0.0 : ms[size_t(q * double(ms.size() - 1))]; };
    std::printf("%-34s %7zu calls  p50 %8.2f ms  p99 %8.2f ms  max %8.2f ms\n", what, ms.size(),
                at(0.5), at(0.99), ms.empty() ? 0.0 : ms.back());
  }
};

// A channel of its own (its own TCP connection): a distinct channel argument keeps gRPC from
// sharing one subchannel between them.
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& address, int i) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetInt("gonio.load_bench.client", i);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

std::optional<proto::JobStatus> GetJob(proto::JobService::Stub& jobs, const std::string& id,
                                       grpc::Status* status = nullptr) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  proto::GetJobRequest req;
  req.set_job_id(id);
  proto::JobStatus st;
  const grpc::Status s = jobs.Get(&ctx, req, &st);
  if (status) *status = s;
  if (!s.ok()) return std::nullopt;
  return st;
}

int Run(const Options& o) {
  test_common::TempDir dir("gonio-load-bench");
  std::vector<std::string> argv = {BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                                   "--data-dir", dir.File("data")};
  argv.insert(argv.end(), o.coordinator_flags.begin(), o.coordinator_flags.end());
  BackgroundProcess coordinator(argv, dir.File("coordinator"));
  const std::string address = coordinator.WaitForStdoutLine("listening on ", 60);
  auto jobs = proto::JobService::NewStub(OwnChannel(address, -1));

  // The job: 32 directions of the rough interface, ~2 s each on a free core, far more than the
  // workers finish during the load; it is cancelled at the end.
  absl::StatusOr<proto::Material> material = proto::LoadMaterialFile(
      test_common::SourcePath("client/presets/rough-interface-1.5.textproto"));
  if (!material.ok()) {
    std::fprintf(stderr, "%s\n", material.status().ToString().c_str());
    return 2;
  }
  std::string job;
  {
    grpc::ClientContext ctx;
    proto::SubmitRequest req;
    *req.mutable_material() = *material;
    for (int i = 0; i < 32; ++i) req.mutable_plan()->add_theta_deg(2.5 * i);
    // Far more than the load lasts, even on a loaded machine; it is cancelled at the end.
    req.mutable_plan()->set_rays(600000);
    req.mutable_plan()->set_wavelengths(4);
    proto::SubmitResponse resp;
    const grpc::Status s = jobs->Submit(&ctx, req, &resp);
    if (!s.ok()) {
      std::fprintf(stderr, "submit: %s\n", s.error_message().c_str());
      return 2;
    }
    job = resp.job_id();
  }
  std::vector<std::unique_ptr<BackgroundProcess>> workers;
  for (int w = 0; w < o.workers; ++w) {
    workers.push_back(std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address, "--threads",
                                 "1", "--name", "load-" + std::to_string(w)},
        dir.File("worker-" + std::to_string(w))));
  }
  const bool busy = test_common::WaitUntil(
      [&] {
        const auto st = GetJob(*jobs, job);
        return st && st->tasks_running() == uint32_t(o.workers);
      },
      60);
  if (!busy) {
    std::fprintf(stderr, "the %d workers did not all take a task within 60 s\n%s\n", o.workers,
                 coordinator.Stderr().c_str());
    return 2;
  }
  const ProcStatus idle = ReadProcStatus(coordinator.pid());
  std::printf("coordinator pid %d with %d workers busy: %ld threads, RSS %.1f MB\n",
              coordinator.pid(), o.workers, idle.threads, idle.rss_kb / 1024.0);

  Errors errors;
  // Watch streams, each on its own channel.
  std::atomic<int> watching{0}, finished{0};
  std::vector<std::thread> watchers;
  std::vector<std::unique_ptr<grpc::ClientContext>> watch_contexts(o.watchers);
  for (int i = 0; i < o.watchers; ++i) {
    watch_contexts[i] = std::make_unique<grpc::ClientContext>();
    // A connect that fails on a machine under load is retried until the stream opens; a refusal
    // by the coordinator (--max-watch-streams) still ends the stream with its error.
    watch_contexts[i]->set_wait_for_ready(true);
    watchers.emplace_back([&, i] {
      auto stub = proto::JobService::NewStub(OwnChannel(address, 1000 + i));
      proto::WatchJobRequest req;
      req.set_job_id(job);
      auto reader = stub->Watch(watch_contexts[i].get(), req);
      proto::JobStatus st;
      bool first = true, final = false;
      while (reader->Read(&st)) {
        if (first) watching.fetch_add(1);
        first = false;
        final = st.state() == proto::SUCCEEDED || st.state() == proto::FAILED ||
                st.state() == proto::CANCELLED;
      }
      const grpc::Status s = reader->Finish();
      if (!s.ok()) {
        errors.Add("watch " + std::to_string(i) + ": " + std::to_string(s.error_code()) + " " +
                   s.error_message());
      } else if (!final) {
        errors.Add("watch " + std::to_string(i) + " ended before the job (last state " +
                   proto::JobState_Name(st.state()) + ")");
      }
      finished.fetch_add(1);
    });
  }
  if (!test_common::WaitUntil([&] { return watching.load() == o.watchers; }, 60)) {
    errors.Add(std::to_string(o.watchers - watching.load()) + " watch streams never opened");
  }
  std::printf("%d watch streams open\n", watching.load());

  // Peak threads and RSS of the coordinator, sampled while the load runs.
  std::atomic<bool> sampling{true};
  ProcStatus peak;
  std::thread sampler([&] {
    while (sampling) {
      const ProcStatus s = ReadProcStatus(coordinator.pid());
      peak.threads = std::max(peak.threads, s.threads);
      peak.rss_kb = std::max(peak.rss_kb, s.rss_kb);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  const auto done_before = GetJob(*jobs, job);

  // Phase 1: status processes.
  Latencies process_latency;
  {
    const auto end = Clock::now() + std::chrono::duration<double>(o.seconds);
    std::vector<std::thread> pollers;
    for (int i = 0; i < o.pollers; ++i) {
      pollers.emplace_back([&, i] {
        const std::string out = dir.File("status-" + std::to_string(i) + ".json");
        const std::vector<std::string> argv = {BinaryPath("gonio"), "status", job, "--json",
                                               "--coordinator",     address};
        std::vector<double> ms;
        while (Clock::now() < end) {
          const auto t0 = Clock::now();
          const int code = Spawn(argv, out);
          ms.push_back(1000.0 * Seconds(Clock::now() - t0));
          const std::string text = test_common::ReadFile(out);
          if (code != 0 || text.find("\"state\"") == std::string::npos ||
              text.find(job) == std::string::npos) {
            errors.Add("gonio status (poller " + std::to_string(i) + "): exit " +
                       std::to_string(code) + ", stdout '" + text + "', stderr '" +
                       test_common::ReadFile(out + ".err") + "'");
          }
        }
        process_latency.Add(ms);
      });
    }
    for (std::thread& t : pollers) t.join();
  }
  // Phase 2: gRPC channels.
  Latencies rpc_latency;
  {
    const auto end = Clock::now() + std::chrono::duration<double>(o.seconds);
    std::vector<std::thread> pollers;
    for (int i = 0; i < o.pollers; ++i) {
      pollers.emplace_back([&, i] {
        auto stub = proto::JobService::NewStub(OwnChannel(address, i));
        std::vector<double> ms;
        while (Clock::now() < end) {
          const auto t0 = Clock::now();
          grpc::Status s;
          const auto st = GetJob(*stub, job, &s);
          ms.push_back(1000.0 * Seconds(Clock::now() - t0));
          if (!st) {
            errors.Add("Get (channel " + std::to_string(i) +
                       "): " + std::to_string(s.error_code()) + " " + s.error_message());
          }
        }
        rpc_latency.Add(ms);
      });
    }
    for (std::thread& t : pollers) t.join();
  }
  sampling = false;
  sampler.join();

  const auto after = GetJob(*jobs, job);
  if (!after || after->state() != proto::RUNNING) {
    errors.Add("the job was not RUNNING through the load (now " +
               (after ? proto::JobState_Name(after->state()) : std::string("unknown")) +
               "): it must outlast the polling");
  }
  const uint32_t tasks_during =
      after && done_before ? after->tasks_done() - done_before->tasks_done() : 0;
  // The end: every watcher must see the job end.
  {
    grpc::ClientContext ctx;
    proto::CancelJobRequest req;
    req.set_job_id(job);
    proto::JobStatus st;
    const grpc::Status s = jobs->Cancel(&ctx, req, &st);
    if (!s.ok()) errors.Add("cancel: " + s.error_message());
  }
  if (!test_common::WaitUntil([&] { return finished.load() == o.watchers; }, 60)) {
    // A stream that hangs is cut off (and counted by its thread as an error).
    for (auto& c : watch_contexts) c->TryCancel();
  }
  for (std::thread& t : watchers) t.join();
  const ProcStatus end_status = ReadProcStatus(coordinator.pid());

  std::printf("\nload: %d status clients, %d watch streams, %d workers (%u tasks done meanwhile)\n",
              o.pollers, o.watchers, o.workers, tasks_during);
  process_latency.Print("gonio status (process wall time)");
  rpc_latency.Print("JobService.Get (own channel)");
  std::printf("coordinator threads: %ld idle, %ld peak under load, %ld at the end\n", idle.threads,
              peak.threads, end_status.threads);
  std::printf("coordinator RSS: %.1f MB idle, %.1f MB peak under load, %.1f MB at the end\n",
              idle.rss_kb / 1024.0, peak.rss_kb / 1024.0, end_status.rss_kb / 1024.0);
  std::printf("errors: %d\n", errors.count());
  errors.Print();
  for (auto& w : workers) w->Kill();
  coordinator.Kill();
  return errors.count() == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> double {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::atof(argv[++i]);
    };
    if (a == "--pollers") {
      o.pollers = int(value());
    } else if (a == "--watchers") {
      o.watchers = int(value());
    } else if (a == "--workers") {
      o.workers = int(value());
    } else if (a == "--seconds") {
      o.seconds = value();
    } else if (a == "--coordinator-flag" && i + 1 < argc) {
      o.coordinator_flags.push_back(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: load_bench [--pollers N] [--watchers N] [--workers N] [--seconds S] "
                   "[--coordinator-flag FLAG]...\n");
      return 2;
    }
  }
  if (o.pollers < 1 || o.watchers < 0 || o.workers < 1 || !(o.seconds > 0)) {
    std::fprintf(stderr, "load_bench: counts must be positive\n");
    return 2;
  }
  return Run(o);
}
