// How the coordinator scales (issue 14). Two runs against a real gonio-coordinator process:
//  1. The same job with 1 and with 2 gonio-worker processes of one thread each: wall time,
//     speedup, and the coordinator's CPU per task (its overhead, from /proc/PID/stat).
//  2. Coordinator only: 200 simulated workers (threads in this process, each with a channel of
//     its own, speaking the real WorkerService protocol) on a 10,000-task job; each task is
//     answered at once with a small real capture tree (traced before the clock starts). Prints
//     tasks per second through lease -> complete -> merge, p50/p99 lease latency, and the
//     coordinator's CPU time and peak memory.
//   cmake --build BUILD --target coordinator_scaling_bench gonio-coordinator gonio-worker &&
//   BUILD/bin/coordinator_scaling_bench [--workers 200] [--tasks 10000] [--skip-processes]
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gonio/client/presets.h"
#include "gonio/proto/plan.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/worker/tracer.h"
#include "grpcpp/grpcpp.h"
#include "spdlog/spdlog.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string Bin(const std::string& name) { return std::string(GONIO_BIN_DIR) + "/" + name; }

// A child process with stdout in a file; killed (SIGTERM, then SIGKILL) when destroyed.
class Child {
 public:
  Child(std::vector<std::string> argv, const std::string& out) {
    pid_ = fork();
    if (pid_ == 0) {
      FILE* f = std::freopen(out.c_str(), "w", stdout);
      (void)f;
      if (!std::getenv("BENCH_VERBOSE")) std::freopen("/dev/null", "w", stderr);
      std::vector<char*> args;
      for (std::string& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Child() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 200; ++i) {
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

// utime + stime of a process, seconds.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(s.substr(close + 2));
  std::vector<std::string> f;
  std::string x;
  while (rest >> x) f.push_back(x);
  if (f.size() < 13) return 0;
  // Fields after the name start at 3 (state): utime is field 14, stime 15.
  return (std::stod(f[11]) + std::stod(f[12])) / double(sysconf(_SC_CLK_TCK));
}

// VmHWM (peak resident set) of a process, MiB.
double PeakRssMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

struct Coordinator {
  std::unique_ptr<Child> child;
  std::string address;
};

Coordinator StartCoordinator(const std::string& dir) {
  fs::create_directories(dir);
  const std::string out = dir + "/stdout";
  Coordinator c;
  c.child = std::make_unique<Child>(
      std::vector<std::string>{Bin("gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir",
                               dir + "/data", "--lease-seconds", "60"},
      out);
  for (int i = 0; i < 400; ++i) {
    std::ifstream in(out);
    std::string line;
    if (std::getline(in, line) && line.rfind("listening on ", 0) == 0 && !in.eof()) {
      c.address = line.substr(13);
      return c;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  std::fprintf(stderr, "coordinator did not start\n");
  std::exit(1);
}

std::shared_ptr<grpc::Channel> Channel(const std::string& address, int id) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  args.SetInt("gonio.bench.channel", id);  // a connection of its own, as a worker host has
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

std::string SubmitJob(gonio::proto::JobService::Stub& jobs, const gonio::proto::Material& m,
                      const gonio::proto::SamplingPlan& plan) {
  grpc::ClientContext ctx;
  gonio::proto::SubmitRequest req;
  *req.mutable_material() = m;
  *req.mutable_plan() = plan;
  gonio::proto::SubmitResponse resp;
  grpc::Status s = jobs.Submit(&ctx, req, &resp);
  if (!s.ok()) {
    std::fprintf(stderr, "submit: %s\n", s.error_message().c_str());
    std::exit(1);
  }
  return resp.job_id();
}

gonio::proto::JobStatus WaitDone(gonio::proto::JobService::Stub& jobs, const std::string& id) {
  for (;;) {
    grpc::ClientContext ctx;
    gonio::proto::GetJobRequest req;
    req.set_job_id(id);
    gonio::proto::JobStatus st;
    if (jobs.Get(&ctx, req, &st).ok() &&
        (st.state() == gonio::proto::SUCCEEDED || st.state() == gonio::proto::FAILED)) {
      return st;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

gonio::proto::SamplingPlan Grid(int ntheta, int nphi, uint64_t rays) {
  gonio::proto::SamplingPlan plan;
  // Below 60 degrees: grazing incidence makes this film's tasks far costlier to trace.
  for (int i = 0; i < ntheta; ++i) plan.add_theta_deg(60.0 * i / ntheta);
  for (int j = 0; j < nphi; ++j) plan.add_phi_deg(360.0 * j / nphi);
  plan.set_rays(rays);
  return plan;
}

void ProcessRun(const gonio::proto::Material& m, const std::string& base) {
  const gonio::proto::SamplingPlan plan = Grid(12, 2, 10000);
  const int tasks = 24;
  double wall[3] = {0, 0, 0};
  for (int n : {1, 2}) {
    Coordinator c = StartCoordinator(base + "/proc" + std::to_string(n));
    auto jobs = gonio::proto::JobService::NewStub(Channel(c.address, 0));
    std::vector<std::unique_ptr<Child>> workers;
    for (int i = 0; i < n; ++i) {
      workers.push_back(std::make_unique<Child>(
          std::vector<std::string>{Bin("gonio-worker"), "--coordinator", c.address, "--threads",
                                   "1", "--name", "bench-" + std::to_string(i)},
          base + "/worker" + std::to_string(n) + "-" + std::to_string(i)));
    }
    const double cpu0 = ProcessCpuSeconds(c.child->pid());
    const auto t0 = Clock::now();
    const std::string id = SubmitJob(*jobs, m, plan);
    const gonio::proto::JobStatus st = WaitDone(*jobs, id);
    wall[n] = Seconds(Clock::now() - t0);
    const double cpu = ProcessCpuSeconds(c.child->pid()) - cpu0;
    std::printf(
        "%d worker process(es) x 1 thread: %d tasks in %.2f s (%s); coordinator CPU "
        "%.3f s = %.2f ms per task\n",
        n, tasks, wall[n], gonio::proto::JobState_Name(st.state()).c_str(), cpu,
        1000 * cpu / tasks);
    std::fflush(stdout);
  }
  std::printf("speedup 2 vs 1 worker processes: %.2f (ideal 2 on an idle 2-core machine)\n",
              wall[1] / wall[2]);
}

void LoadRun(const gonio::proto::Material& m, const std::string& base, int nworkers, int ntasks) {
  const int nphi = 100;
  const gonio::proto::SamplingPlan plan = Grid((ntasks + nphi - 1) / nphi, nphi, 10);
  const std::vector<gonio::proto::Direction> dirs =
      gonio::proto::IncidentDirections(gonio::proto::WithDefaults(plan));
  ntasks = static_cast<int>(dirs.size());
  // Real capture trees (10 rays each), traced before the clock starts.
  std::vector<gonio::proto::CaptureTree> trees(dirs.size());
  const auto trace0 = Clock::now();
  const gonio::proto::SamplingPlan full = gonio::proto::WithDefaults(plan);
  gonio::worker::TraceOptions topt;
  topt.threads = 1;
  for (size_t i = 0; i < dirs.size(); ++i) {
    auto t = gonio::worker::TraceTask(m, full, static_cast<uint32_t>(i), dirs[i], topt);
    if (!t.ok()) {
      std::fprintf(stderr, "trace: %s\n", t.status().ToString().c_str());
      std::exit(1);
    }
    trees[i] = std::move(*t);
  }
  size_t bytes = 0;
  for (const auto& t : trees) bytes += t.ByteSizeLong();
  std::printf(
      "load run: %d tasks, %d simulated workers; trees traced in %.1f s, %.0f bytes "
      "each on average\n",
      ntasks, nworkers, Seconds(Clock::now() - trace0), double(bytes) / ntasks);
  std::fflush(stdout);

  Coordinator c = StartCoordinator(base + "/load");
  auto jobs = gonio::proto::JobService::NewStub(Channel(c.address, 0));
  std::atomic<bool> done{false};
  std::mutex mu;
  std::vector<double> lease_ms;
  std::atomic<int> completed{0}, refused{0}, errors{0};
  std::vector<std::thread> threads;
  std::atomic<int> registered{0};
  for (int w = 0; w < nworkers; ++w) {
    threads.emplace_back([&, w] {
      auto stub = gonio::proto::WorkerService::NewStub(Channel(c.address, w + 1));
      std::string worker_id;
      {
        grpc::ClientContext ctx;
        gonio::proto::RegisterRequest req;
        req.set_name("sim-" + std::to_string(w));
        req.set_threads(1);
        gonio::proto::RegisterResponse resp;
        if (!stub->Register(&ctx, req, &resp).ok()) {
          ++errors;
          return;
        }
        worker_id = resp.worker_id();
      }
      ++registered;
      std::vector<double> mine;
      while (!done.load()) {
        gonio::proto::LeaseResponse lease;
        {
          grpc::ClientContext ctx;
          gonio::proto::LeaseRequest req;
          req.set_worker_id(worker_id);
          const auto t0 = Clock::now();
          const grpc::Status s = stub->Lease(&ctx, req, &lease);
          const double ms = 1000 * Seconds(Clock::now() - t0);
          if (!s.ok()) {
            ++errors;
            continue;
          }
          if (!lease.has_task()) {
            std::this_thread::sleep_for(
                std::chrono::milliseconds(int(1000 * std::min(0.2, lease.retry_after_seconds()))));
            continue;
          }
          mine.push_back(ms);
        }
        grpc::ClientContext ctx;
        gonio::proto::CompleteRequest req;
        req.set_worker_id(worker_id);
        req.set_lease_id(lease.task().lease_id());
        *req.mutable_tree() = trees.at(lease.task().task_index());
        gonio::proto::CompleteResponse resp;
        if (!stub->Complete(&ctx, req, &resp).ok()) {
          ++errors;
        } else if (resp.accepted()) {
          ++completed;
        } else {
          ++refused;
        }
      }
      std::lock_guard lock(mu);
      lease_ms.insert(lease_ms.end(), mine.begin(), mine.end());
    });
  }
  while (registered.load() + errors.load() < nworkers) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double cpu0 = ProcessCpuSeconds(c.child->pid());
  const auto t0 = Clock::now();
  const std::string id = SubmitJob(*jobs, m, plan);
  const gonio::proto::JobStatus st = WaitDone(*jobs, id);
  const double wall = Seconds(Clock::now() - t0);
  const double cpu = ProcessCpuSeconds(c.child->pid()) - cpu0;
  const double rss = PeakRssMiB(c.child->pid());
  done = true;
  for (auto& t : threads) t.join();
  std::sort(lease_ms.begin(), lease_ms.end());
  auto pct = [&](double p) {
    return lease_ms.empty()
               ? 0.0
               : lease_ms[std::min(lease_ms.size() - 1, size_t(p * double(lease_ms.size())))];
  };
  std::printf(
      "load run: job %s in %.2f s: %.0f tasks/s through lease -> complete -> merge "
      "(%d accepted, %d refused, %d RPC errors)\n",
      gonio::proto::JobState_Name(st.state()).c_str(), wall, ntasks / wall, completed.load(),
      refused.load(), errors.load());
  std::printf("load run: lease latency p50 %.2f ms, p99 %.2f ms (%zu leases)\n", pct(0.50),
              pct(0.99), lease_ms.size());
  std::printf(
      "load run: coordinator CPU %.2f s (%.3f ms per task, %.0f%% of one core), peak "
      "RSS %.0f MiB\n",
      cpu, 1000 * cpu / ntasks, 100 * cpu / wall, rss);
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  int nworkers = 200, ntasks = 10000;
  bool processes = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--workers" && i + 1 < argc) nworkers = std::atoi(argv[++i]);
    if (a == "--tasks" && i + 1 < argc) ntasks = std::atoi(argv[++i]);
    if (a == "--skip-processes") processes = false;
  }
  auto m = gonio::client::LoadPreset("thin-film-310.5");
  if (!m.ok()) return 1;
  const std::string base =
      (fs::temp_directory_path() / ("coordinator-scaling-" + std::to_string(getpid()))).string();
  fs::create_directories(base);
  if (processes) ProcessRun(*m, base);
  LoadRun(*m, base, nworkers, ntasks);
  std::error_code ec;
  fs::remove_all(base, ec);
  return 0;
}
