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
//       [--history 100000] [--repeat N] [--no-targets]
// Issue 27's targets for the load run (medians over --repeat runs): >= 2000 tasks/s, <= 0.3 ms of
// coordinator CPU per task, lease p99 <= 50 ms, with heartbeats at the default lease; and with
// --history finished jobs in the store, a per-task CPU cost within 1.2x of an empty store's. It
// exits non-zero below them (and on any error; --no-targets: on errors only).
#include <signal.h>
#include <sqlite3.h>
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
  // A coordinator started before on this directory (SeedHistory's) left its own address there.
  std::error_code ec;
  fs::remove(out, ec);
  Coordinator c;
  c.child =
      std::make_unique<Child>(std::vector<std::string>{Bin("gonio-coordinator"), "--listen",
                                                       "127.0.0.1:0", "--data-dir", dir + "/data"},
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

// Figures of one load run.
struct LoadFigures {
  bool ok = false;  // SUCCEEDED, every task accepted once, no RPC errors
  double tasks_per_s = 0, cpu_ms_per_task = 0, p50_ms = 0, p99_ms = 0, rss_mib = 0;
  int heartbeats = 0;
};

// Writes `jobs` finished (SUCCEEDED) one-task jobs into the store of `data_dir`, created by a
// coordinator started and stopped here: the history a long-lived coordinator accumulates.
void SeedHistory(const std::string& dir, int jobs) {
  { Coordinator c = StartCoordinator(dir); }  // creates the schema, then stops
  sqlite3* db = nullptr;
  if (sqlite3_open((dir + "/data/jobs.sqlite").c_str(), &db) != SQLITE_OK) {
    std::fprintf(stderr, "history: cannot open the store\n");
    std::exit(1);
  }
  auto exec = [&](const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      std::fprintf(stderr, "history: %s\n", err ? err : "?");
      std::exit(1);
    }
  };
  exec("BEGIN");
  sqlite3_stmt* job = nullptr;
  sqlite3_stmt* task = nullptr;
  sqlite3_stmt* attempt = nullptr;
  sqlite3_stmt* owner = nullptr;
  sqlite3_prepare_v2(db,
                     "INSERT INTO jobs (id, state, material, plan, material_name, created_ms, "
                     "updated_ms, tasks_total, tasks_done) VALUES (?, 'SUCCEEDED', x'', x'', "
                     "'history', ?, ?, 1, 1)",
                     -1, &job, nullptr);
  sqlite3_prepare_v2(db,
                     "INSERT INTO tasks (job_id, idx, theta_deg, phi_deg, state, attempts, "
                     "worker_id, leased_ms, done_ms) VALUES (?, 0, 0, 0, 'DONE', 1, 'w-old', ?, ?)",
                     -1, &task, nullptr);
  sqlite3_prepare_v2(db,
                     "INSERT INTO task_attempts (job_id, idx, attempt, lease_id, worker_id, "
                     "started_ms, ended_ms, outcome) VALUES (?, 0, 1, ?, 'w-old', ?, ?, "
                     "'succeeded')",
                     -1, &attempt, nullptr);
  sqlite3_prepare_v2(db, "INSERT INTO job_owners (job_id, owner) VALUES (?, '')", -1, &owner,
                     nullptr);
  if (!job || !task || !attempt || !owner) {
    std::fprintf(stderr, "history: %s\n", sqlite3_errmsg(db));
    std::exit(1);
  }
  const int64_t t0 = 1'700'000'000'000;
  for (int i = 0; i < jobs; ++i) {
    char id[32];
    std::snprintf(id, sizeof id, "j-h%011d", i);
    char lease[32];
    std::snprintf(lease, sizeof lease, "l-h%014d", i);
    const int64_t t = t0 + i;
    for (sqlite3_stmt* st : {job, task, attempt, owner}) {
      sqlite3_reset(st);
      sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    }
    sqlite3_bind_int64(job, 2, t);
    sqlite3_bind_int64(job, 3, t);
    sqlite3_bind_int64(task, 2, t);
    sqlite3_bind_int64(task, 3, t);
    sqlite3_bind_text(attempt, 2, lease, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(attempt, 3, t);
    sqlite3_bind_int64(attempt, 4, t);
    for (sqlite3_stmt* st : {job, task, attempt, owner}) {
      if (sqlite3_step(st) != SQLITE_DONE) {
        std::fprintf(stderr, "history: %s\n", sqlite3_errmsg(db));
        std::exit(1);
      }
    }
  }
  for (sqlite3_stmt* st : {job, task, attempt, owner}) sqlite3_finalize(st);
  exec("COMMIT");
  sqlite3_close(db);
}

// The coordinator alone: `nworkers` simulated workers (threads here, each with a channel of its
// own) lease, heartbeat (every heartbeat_seconds the coordinator gives, for the lease held then,
// as gonio-worker does) and complete at once with the pre-traced tree of the task.
LoadFigures LoadRun(const gonio::proto::Material& m, const std::string& dir,
                    const gonio::proto::SamplingPlan& plan,
                    const std::vector<gonio::proto::CaptureTree>& trees, int nworkers) {
  const int ntasks = static_cast<int>(trees.size());
  Coordinator c = StartCoordinator(dir);
  auto jobs = gonio::proto::JobService::NewStub(Channel(c.address, 0));
  std::atomic<bool> done{false};
  std::mutex mu;
  std::vector<double> lease_ms;
  std::atomic<int> completed{0}, refused{0}, errors{0}, heartbeats{0}, transient{0};
  std::atomic<int> registered{0};
  // A failed call: UNAVAILABLE or a deadline is the transport (a connection refused or reset on
  // a loaded machine; a CI run once met one among ~6000 calls), which gonio-worker waits out
  // and retries (worker/worker_loop.cpp, Unreachable), and so do these; any other code is an
  // error of the coordinator's and fails the run. Both are counted and the first few named.
  std::vector<std::string> failures;
  auto failed = [&](const char* rpc, const grpc::Status& s) {
    const bool retry = s.error_code() == grpc::StatusCode::UNAVAILABLE ||
                       s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
    ++(retry ? transient : errors);
    std::lock_guard l(mu);
    if (failures.size() < 5) {
      failures.push_back(std::string(rpc) + ": code " + std::to_string(int(s.error_code())) + ", " +
                         s.error_message() + (retry ? " (retried)" : ""));
    }
    if (retry) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return retry;
  };
  std::atomic<double> heartbeat_seconds{10.0};
  struct SimWorker {
    std::unique_ptr<gonio::proto::WorkerService::Stub> stub;
    std::string id;
    std::mutex mu;
    std::string lease;  // held now, '' between tasks
  };
  std::vector<std::unique_ptr<SimWorker>> sim(nworkers);
  for (int w = 0; w < nworkers; ++w) {
    sim[w] = std::make_unique<SimWorker>();
    sim[w]->stub = gonio::proto::WorkerService::NewStub(Channel(c.address, w + 1));
  }
  std::vector<std::thread> threads;
  for (int w = 0; w < nworkers; ++w) {
    threads.emplace_back([&, w] {
      SimWorker& me = *sim[w];
      {
        gonio::proto::RegisterRequest req;
        req.set_name("sim-" + std::to_string(w));
        req.set_threads(1);
        gonio::proto::RegisterResponse resp;
        for (;;) {
          grpc::ClientContext ctx;
          const grpc::Status s = me.stub->Register(&ctx, req, &resp);
          if (s.ok()) break;
          if (!failed("Register", s)) return;
        }
        me.id = resp.worker_id();
        if (resp.heartbeat_seconds() > 0) heartbeat_seconds = resp.heartbeat_seconds();
      }
      ++registered;
      std::vector<double> mine;
      while (!done.load()) {
        gonio::proto::LeaseResponse lease;
        {
          grpc::ClientContext ctx;
          gonio::proto::LeaseRequest req;
          req.set_worker_id(me.id);
          const auto t0 = Clock::now();
          const grpc::Status s = me.stub->Lease(&ctx, req, &lease);
          const double ms = 1000 * Seconds(Clock::now() - t0);
          if (!s.ok()) {
            failed("Lease", s);
            continue;
          }
          if (!lease.has_task()) {
            std::this_thread::sleep_for(
                std::chrono::milliseconds(int(1000 * std::min(0.2, lease.retry_after_seconds()))));
            continue;
          }
          mine.push_back(ms);
        }
        {
          std::lock_guard l(me.mu);
          me.lease = lease.task().lease_id();
        }
        gonio::proto::CompleteRequest req;
        req.set_worker_id(me.id);
        req.set_lease_id(lease.task().lease_id());
        *req.mutable_tree() = trees.at(lease.task().task_index());
        gonio::proto::CompleteResponse resp;
        grpc::Status s;
        do {
          grpc::ClientContext ctx;
          s = me.stub->Complete(&ctx, req, &resp);
        } while (!s.ok() && failed("Complete", s));
        if (!s.ok()) {
          // counted by failed()
        } else if (resp.accepted()) {
          ++completed;
        } else {
          ++refused;
        }
        std::lock_guard l(me.mu);
        me.lease.clear();
      }
      std::lock_guard lock(mu);
      lease_ms.insert(lease_ms.end(), mine.begin(), mine.end());
    });
  }
  while (registered.load() + errors.load() < nworkers) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Heartbeats at the default lease: every worker holding a lease heartbeats it once per
  // heartbeat_seconds, spread over that interval.
  std::thread beater([&] {
    auto next = Clock::now();
    while (!done.load()) {
      for (int w = 0; w < nworkers && !done.load(); ++w) {
        std::string lease;
        {
          std::lock_guard l(sim[w]->mu);
          lease = sim[w]->lease;
        }
        next += std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(heartbeat_seconds.load() / nworkers));
        std::this_thread::sleep_until(next);
        if (lease.empty()) continue;
        grpc::ClientContext ctx;
        gonio::proto::HeartbeatRequest req;
        req.set_worker_id(sim[w]->id);
        req.set_lease_id(lease);
        gonio::proto::HeartbeatResponse resp;
        if (const grpc::Status s = sim[w]->stub->Heartbeat(&ctx, req, &resp); s.ok()) {
          ++heartbeats;
        } else {
          failed("Heartbeat", s);  // the next round heartbeats again, as gonio-worker does
        }
      }
    }
  });
  const double cpu0 = ProcessCpuSeconds(c.child->pid());
  const auto t0 = Clock::now();
  const std::string id = SubmitJob(*jobs, m, plan);
  const gonio::proto::JobStatus st = WaitDone(*jobs, id);
  const double wall = Seconds(Clock::now() - t0);
  const double cpu = ProcessCpuSeconds(c.child->pid()) - cpu0;
  LoadFigures f;
  f.rss_mib = PeakRssMiB(c.child->pid());
  done = true;
  for (auto& t : threads) t.join();
  beater.join();
  std::sort(lease_ms.begin(), lease_ms.end());
  auto pct = [&](double p) {
    return lease_ms.empty()
               ? 0.0
               : lease_ms[std::min(lease_ms.size() - 1, size_t(p * double(lease_ms.size())))];
  };
  f.ok = st.state() == gonio::proto::SUCCEEDED && completed.load() == ntasks && errors.load() == 0;
  f.tasks_per_s = ntasks / wall;
  f.cpu_ms_per_task = 1000 * cpu / ntasks;
  f.p50_ms = pct(0.50);
  f.p99_ms = pct(0.99);
  f.heartbeats = heartbeats.load();
  std::printf(
      "  job %s in %.2f s: %.0f tasks/s (%d accepted, %d refused, %d RPC errors, %d transient "
      "ones retried, %d heartbeats); lease p50 %.2f ms, p99 %.2f ms; coordinator CPU %.3f ms "
      "per task (%.0f%% of one core), peak RSS %.0f MiB\n",
      gonio::proto::JobState_Name(st.state()).c_str(), wall, f.tasks_per_s, completed.load(),
      refused.load(), errors.load(), transient.load(), f.heartbeats, f.p50_ms, f.p99_ms,
      f.cpu_ms_per_task, 100 * cpu / wall, f.rss_mib);
  for (const std::string& e : failures) std::printf("    %s\n", e.c_str());
  std::fflush(stdout);
  return f;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Issue 27's targets, each printed with its ratio; false when one is missed.
bool LoadRuns(const gonio::proto::Material& m, const std::string& base, int nworkers, int ntasks,
              int history, int repeat, bool targets) {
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
      "load run: %d tasks, %d simulated workers, heartbeats at the default lease; trees traced "
      "in %.1f s, %.0f bytes each on average\n",
      ntasks, nworkers, Seconds(Clock::now() - trace0), double(bytes) / ntasks);
  bool ok = true;
  std::map<std::string, std::vector<double>> fig;
  for (int r = 0; r < repeat; ++r) {
    for (const bool with_history : {false, true}) {
      if (with_history && history == 0) continue;
      const std::string dir =
          base + "/load" + std::to_string(r) + (with_history ? "-history" : "-empty");
      if (with_history) SeedHistory(dir, history);
      std::printf("run %d, %s:\n", r + 1,
                  with_history ? (std::to_string(history) + " finished jobs in history").c_str()
                               : "empty store");
      std::fflush(stdout);
      const LoadFigures f = LoadRun(m, dir, plan, trees, nworkers);
      ok = ok && f.ok;
      const std::string k = with_history ? "history" : "empty";
      fig[k + ".tps"].push_back(f.tasks_per_s);
      fig[k + ".cpu"].push_back(f.cpu_ms_per_task);
      fig[k + ".p99"].push_back(f.p99_ms);
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  }
  const double tps = Median(fig["empty.tps"]), cpu = Median(fig["empty.cpu"]),
               p99 = Median(fig["empty.p99"]);
  std::printf(
      "medians of %d run(s), empty store: %.0f tasks/s (target >= 2000: %.2fx), %.3f ms "
      "CPU per task (target <= 0.3: %.2fx of it), lease p99 %.1f ms (target <= 50: %.2fx "
      "of it)\n",
      repeat, tps, tps / 2000, cpu, cpu / 0.3, p99, p99 / 50);
  bool met = tps >= 2000 && cpu <= 0.3 && p99 <= 50;
  if (history > 0) {
    const double hcpu = Median(fig["history.cpu"]), htps = Median(fig["history.tps"]),
                 hp99 = Median(fig["history.p99"]);
    std::printf(
        "medians of %d run(s), %d finished jobs in history: %.0f tasks/s, %.3f ms CPU per "
        "task, lease p99 %.1f ms; per-task cost %.2fx the empty store's (target <= 1.2)\n",
        repeat, history, htps, hcpu, hp99, hcpu / cpu);
    met = met && hcpu <= 1.2 * cpu;
  }
  if (!ok) std::printf("FAILED: a job did not succeed with every task accepted and no errors\n");
  if (targets && !met) std::printf("FAILED: below issue 27's targets\n");
  return ok && (met || !targets);
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  int nworkers = 200, ntasks = 10000, history = 100000, repeat = 1;
  bool processes = true, targets = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--workers" && i + 1 < argc) nworkers = std::atoi(argv[++i]);
    if (a == "--tasks" && i + 1 < argc) ntasks = std::atoi(argv[++i]);
    if (a == "--history" && i + 1 < argc) history = std::atoi(argv[++i]);
    if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    if (a == "--skip-processes") processes = false;
    if (a == "--no-targets") targets = false;
  }
  auto m = gonio::client::LoadPreset("thin-film-310.5");
  if (!m.ok()) return 1;
  const std::string base =
      (fs::temp_directory_path() / ("coordinator-scaling-" + std::to_string(getpid()))).string();
  fs::create_directories(base);
  if (processes) ProcessRun(*m, base);
  const bool ok = LoadRuns(*m, base, nworkers, ntasks, history, repeat, targets);
  std::error_code ec;
  fs::remove_all(base, ec);
  return ok ? 0 : 1;
}
