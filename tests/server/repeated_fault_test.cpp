// Issue 13, "faults any number of times": one job, during which the coordinator is killed with
// SIGKILL and restarted three times and stopped with SIGTERM and restarted twice. Each outage
// starts while both workers trace a task, lasts longer than a lease, and kills one of them with
// SIGKILL (started again after). The job still SUCCEEDS, its database is byte-identical to the
// embedded `gonio run` of the same material and plan, and the attempts in the tasks table are no
// more than the kills explain: one per task, plus one per killed worker's lease, plus one per
// lease that a SIGKILL of the coordinator cut off between its commit and the worker's receipt
// (counted here, not assumed: a lease in the store that its worker never logged starting).
#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "process.h"
#include "sql_util.h"

namespace gonio {
namespace {

using gonio::testing::SqlInt;
using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;

// The job: 24 incident directions of the rough interface (Figure 6), about 1.2 s a task on one
// core, 4 bins. Each outage lets each worker finish at most the task it holds, and the killed
// workers' tasks stay leased until 10 s after the last restart (server/job_store.h), so the job
// outlasts the five outages with room to spare; the test and the embedded run stay near a minute.
constexpr char kMaterial[] = "rough-interface-1.5";
constexpr char kThetas[] =
    "0,3.5,7,10.5,14,17.5,21,24.5,28,31.5,35,38.5,42,45.5,49,52.5,56,59.5,63,66.5,70,73.5,77,80.5";
constexpr int kTasks = 24;
constexpr char kRays[] = "200000";
constexpr char kWavelengths[] = "4";

struct LeasedTask {
  int idx = -1;
  std::string worker_id;
};

// The job's LEASED tasks, read from the store file (the coordinator may be running: WAL lets a
// reader in beside it; or dead: the reader recovers the log).
std::vector<LeasedTask> LeasedTasks(const std::string& store, const std::string& job) {
  std::vector<LeasedTask> out;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(store.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 5000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db,
                           "SELECT idx, worker_id FROM tasks WHERE job_id = ? AND state = 'LEASED' "
                           "ORDER BY idx",
                           -1, &st, nullptr) == SQLITE_OK) {
      sqlite3_bind_text(st, 1, job.c_str(), -1, SQLITE_TRANSIENT);
      while (sqlite3_step(st) == SQLITE_ROW) {
        const auto* w = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
        out.push_back({sqlite3_column_int(st, 0), w ? w : ""});
      }
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

// A gonio-worker process and what its log says about it.
struct Worker {
  std::unique_ptr<BackgroundProcess> process;
  std::string name;
  // Its id at the coordinator: the last "registered as ID" line.
  std::string Id() const {
    static const std::regex re("registered as (w-[0-9a-f]+)");
    std::string id;
    const std::string log = process->Stderr();
    for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator();
         ++it) {
      id = (*it)[1];
    }
    return id;
  }
  // The index of the last task of `job` it started ("task JOB/IDX (theta ..."), or -1.
  int LastStarted(const std::string& job) const {
    const std::regex re("task " + job + "/([0-9]+) \\(theta");
    int idx = -1;
    const std::string log = process->Stderr();
    for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator();
         ++it) {
      idx = std::stoi((*it)[1]);
    }
    return idx;
  }
};

class RepeatedFaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = dir_.File("data");
    store_ = data_ + "/jobs.sqlite";
  }

  void StartCoordinator() {
    coordinator_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen",
                                 "127.0.0.1:" + std::to_string(port_), "--data-dir", data_,
                                 "--lease-seconds", "2", "--drain-seconds", "3",
                                 // The attempts are counted below; the job must not fail on them.
                                 "--max-attempts", "20"},
        dir_.File("coordinator-" + std::to_string(++coordinator_runs_)));
    address_ = coordinator_->WaitForStdoutLine("listening on ", 60);
    port_ = std::stoi(address_.substr(address_.rfind(':') + 1));
    jobs_ = proto::JobService::NewStub(
        grpc::CreateChannel(address_, grpc::InsecureChannelCredentials()));
  }

  void StartWorker(Worker& w, const std::string& name) {
    w.name = name;
    w.process = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address_, "--threads",
                                 "1", "--name", name},
        dir_.File("worker-" + name));
  }

  std::optional<proto::JobStatus> Get(const std::string& id) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    proto::GetJobRequest req;
    req.set_job_id(id);
    proto::JobStatus st;
    if (!jobs_->Get(&ctx, req, &st).ok()) return std::nullopt;
    return st;
  }

  std::string Logs() {
    std::string all = "--- coordinator ---\n" + coordinator_->Stderr();
    for (const Worker& w : workers_) {
      if (w.process) all += "--- worker " + w.name + " ---\n" + w.process->Stderr();
    }
    return all;
  }

  TempDir dir_{"gonio-repeated-fault"};
  std::string data_, store_, address_;
  int port_ = 0;
  int coordinator_runs_ = 0;
  std::unique_ptr<BackgroundProcess> coordinator_;
  std::unique_ptr<proto::JobService::Stub> jobs_;
  Worker workers_[2];
};

TEST_F(RepeatedFaultTest, JobSurvivesThreeKillsAndTwoSigtermsOfTheCoordinatorAndAWorkerKillEach) {
  const std::vector<std::string> plan = {"--theta", kThetas,         "--rays",
                                         kRays,     "--wavelengths", kWavelengths};
  // The reference, traced meanwhile by the embedded mode on one thread.
  std::vector<std::string> run = {BinaryPath("gonio"), "run", kMaterial};
  run.insert(run.end(), plan.begin(), plan.end());
  run.insert(run.end(), {"--threads", "1", "-q", "-o", dir_.File("embedded.db")});
  BackgroundProcess embedded(run, dir_.File("embedded"));

  StartCoordinator();
  std::vector<std::string> submit = {BinaryPath("gonio"), "submit", kMaterial};
  submit.insert(submit.end(), plan.begin(), plan.end());
  submit.insert(submit.end(), {"--coordinator", address_});
  const CommandResult submitted = RunCommand(submit, 60);
  ASSERT_EQ(submitted.exit_code, 0) << submitted.Describe();
  std::string job = submitted.out;
  while (!job.empty() && (job.back() == '\n' || job.back() == ' ')) job.pop_back();
  ASSERT_EQ(job.rfind("j-", 0), 0u) << submitted.Describe();

  int restarts[2] = {0, 0};
  StartWorker(workers_[0], "a-0");
  StartWorker(workers_[1], "b-0");

  const std::vector<int> faults = {SIGKILL, SIGTERM, SIGKILL, SIGTERM, SIGKILL};
  int worker_kills = 0, cut_off_leases = 0, explained = 0;
  for (size_t f = 0; f < faults.size(); ++f) {
    SCOPED_TRACE("fault " + std::to_string(f + 1) + " (" + strsignal(faults[f]) + ")");
    // Wait until both workers are tracing tasks of the job (each one's lease in the store, its
    // log naming the task), so the outage finds work in flight on the survivor too; the
    // victims alternate.
    const int victim = int(f % 2);
    ASSERT_TRUE(test_common::WaitUntil(
        [&] {
          int tracing = 0;
          for (const LeasedTask& t : LeasedTasks(store_, job)) {
            for (int w = 0; w < 2; ++w) {
              if (workers_[w].Id() == t.worker_id && workers_[w].LastStarted(job) == t.idx) {
                ++tracing;
              }
            }
          }
          return tracing == 2;
        },
        90))
        << Logs();
    const std::optional<proto::JobStatus> before = Get(job);
    ASSERT_TRUE(before.has_value());
    ASSERT_EQ(before->state(), proto::RUNNING) << "the job must outlast the faults\n" << Logs();
    ASSERT_LT(before->tasks_done(), before->tasks_total());

    // The coordinator goes away.
    coordinator_->Signal(faults[f]);
    const std::optional<int> exit = coordinator_->WaitExit(60);
    ASSERT_TRUE(exit.has_value()) << Logs();
    if (faults[f] == SIGTERM) {
      EXPECT_EQ(*exit, 0) << "SIGTERM drains and exits cleanly\n" << coordinator_->Stderr();
    }
    // What this outage may cost, read from the store now that the coordinator is gone: every
    // lease the victim holds (it dies with them), and every lease of the other worker that a
    // SIGKILL cut off between its commit and its reply (the worker logs starting a task as soon
    // as it has the lease; a coordinator that drains on SIGTERM must cut off none).
    for (const LeasedTask& t : LeasedTasks(store_, job)) {
      for (int w = 0; w < 2; ++w) {
        if (workers_[w].Id() != t.worker_id) continue;
        if (w == victim) {
          ++explained;
          continue;
        }
        if (test_common::WaitUntil([&] { return workers_[w].LastStarted(job) == t.idx; }, 5)) {
          continue;
        }
        std::printf("fault %zu: the lease of task %d never reached worker %s\n", f + 1, t.idx,
                    workers_[w].name.c_str());
        EXPECT_EQ(faults[f], SIGKILL) << "a SIGTERM cut off the lease of task " << t.idx;
        ++explained;
        ++cut_off_leases;
      }
    }
    // During the outage the worker holding a lease dies too; then both come back.
    workers_[victim].process->Signal(SIGKILL);
    ASSERT_TRUE(workers_[victim].process->WaitExit(30).has_value());
    ++worker_kills;
    // Down for longer than a lease (2 s), so the surviving worker's lease would have run out
    // had the restart not given it the downtime back (B5).
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    StartCoordinator();
    const std::string base = victim == 0 ? "a-" : "b-";
    StartWorker(workers_[victim], base + std::to_string(++restarts[victim]));
    std::printf("fault %zu: coordinator %s, worker %s killed, both restarted\n", f + 1,
                faults[f] == SIGKILL ? "killed" : "stopped", workers_[victim].name.c_str());
  }

  ASSERT_TRUE(test_common::WaitUntil(
      [&] {
        const std::optional<proto::JobStatus> st = Get(job);
        return st && (st->state() == proto::SUCCEEDED || st->state() == proto::FAILED);
      },
      240))
      << Logs();
  const std::optional<proto::JobStatus> done = Get(job);
  ASSERT_TRUE(done.has_value());
  ASSERT_EQ(done->state(), proto::SUCCEEDED) << done->error() << "\n" << Logs();

  const CommandResult downloaded = RunCommand(
      {BinaryPath("gonio"), "download", job, "-o", dir_.File("job.db"), "--coordinator", address_},
      60);
  ASSERT_EQ(downloaded.exit_code, 0) << downloaded.Describe();
  ASSERT_EQ(embedded.WaitExit(300), std::optional<int>(0)) << embedded.Stderr();
  const std::string a = test_common::ReadFile(dir_.File("job.db"));
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == test_common::ReadFile(dir_.File("embedded.db")))
      << "the job's database differs from the embedded run's (" << a.size() << " bytes)";

  const int64_t attempts =
      SqlInt(store_, "SELECT SUM(attempts) FROM tasks WHERE job_id = '" + job + "'");
  const int64_t tasks = SqlInt(store_, "SELECT COUNT(*) FROM tasks WHERE job_id = '" + job + "'");
  EXPECT_EQ(tasks, kTasks);
  std::printf(
      "%lld attempts for %lld tasks; the kills explain %d more (%d killed workers' leases, %d "
      "leases cut off by a SIGKILL)\n",
      static_cast<long long>(attempts), static_cast<long long>(tasks), explained,
      explained - cut_off_leases, cut_off_leases);
  EXPECT_EQ(worker_kills, 5);
  EXPECT_GE(attempts, tasks);
  EXPECT_LE(attempts, tasks + explained) << Logs();
  EXPECT_EQ(coordinator_runs_, 6);
}

}  // namespace
}  // namespace gonio
