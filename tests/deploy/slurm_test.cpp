// A real one-node Slurm (issue 14): munged with its own key, socket and pid file; slurmctld and
// slurmd from one slurm.conf in a temporary directory (SlurmUser root, proctrack/linuxproc,
// task/none, select/cons_tres, free ports, the host's short name as the node). The test submits
// deploy/slurm/gonio-workers.sbatch for 2 workers, runs a job to SUCCEEDED, then scancels the
// array in the middle of a second job: the workers hand their tasks back (re-queued at once, long
// before the 30 s lease), and a worker started afterwards finishes the job.
// Skipped, with the daemons' logs, only where this machine cannot run Slurm daemons (not root,
// Slurm or munge not installed, or slurmd never registering its node).
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>

#include "deploy_util.h"
#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

namespace fs = std::filesystem;
using deploy_test::Gonio;
using deploy_test::JobClient;
using deploy_test::StartCoordinatorProcess;
using deploy_test::StartWorkerProcess;
using deploy_test::Trim;
using test_common::BackgroundProcess;
using test_common::CommandResult;
using test_common::FindProgram;
using test_common::RunCommand;
using test_common::TempDir;
using test_common::WaitUntil;

std::string ShortHostName() {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  std::string h = host;
  return h.substr(0, h.find('.'));
}

class SlurmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "a private Slurm cluster needs root (SlurmUser root)";
    for (const char* p :
         {"munged", "slurmctld", "slurmd", "sbatch", "scancel", "squeue", "sinfo"}) {
      if (FindProgram(p).empty()) {
        GTEST_SKIP() << p << " not installed (Debian packages slurm-wlm and munge)";
      }
    }
    dir_ = std::make_unique<TempDir>("gonio-slurm");
    ::chmod(dir_->path().c_str(), 0755);  // munged wants its socket's directory searchable
    tag_ = "gonio-slurm-test-" + std::to_string(::getpid());
    const std::string d = dir_->path();
    // munge: a key of our own, and a socket the cluster's daemons and commands are pointed at.
    {
      std::random_device rd;
      std::string key(1024, '\0');
      for (char& c : key) c = static_cast<char>(rd());
      test_common::WriteFile(d + "/munge.key", key);
      ::chmod((d + "/munge.key").c_str(), 0600);
    }
    munge_socket_ = d + "/munge.sock";
    munged_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{
            FindProgram("munged"), "--foreground", "--force", "--socket=" + munge_socket_,
            "--key-file=" + d + "/munge.key", "--pid-file=" + d + "/munged.pid",
            "--log-file=" + d + "/munged.log", "--seed-file=" + d + "/munged.seed"},
        d + "/munged");
    if (!WaitUntil([&] { return fs::exists(munge_socket_); }, 15)) {
      GTEST_SKIP() << "munged does not start here:\n" << munged_->Stderr();
    }
    fs::create_directories(d + "/state");
    fs::create_directories(d + "/spool");
    conf_ = d + "/slurm.conf";
    const std::string node = ShortHostName();
    const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
    std::ofstream(conf_) << "ClusterName=gonio-test\n"
                         << "SlurmctldHost=" << node << "(127.0.0.1)\n"
                         << "SlurmUser=root\nSlurmdUser=root\n"
                         << "SlurmctldPort=" << test_common::FreePort() << "\n"
                         << "SlurmdPort=" << test_common::FreePort() << "\n"
                         << "AuthType=auth/munge\nCredType=cred/munge\n"
                         << "AuthInfo=socket=" << munge_socket_ << "\n"
                         << "StateSaveLocation=" << d << "/state\n"
                         << "SlurmdSpoolDir=" << d << "/spool\n"
                         << "SlurmctldPidFile=" << d << "/slurmctld.pid\n"
                         << "SlurmdPidFile=" << d << "/slurmd.pid\n"
                         << "SlurmctldLogFile=" << d << "/slurmctld.log\n"
                         << "SlurmdLogFile=" << d << "/slurmd.log\n"
                         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
                         << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
                         << "SchedulerType=sched/builtin\nReturnToService=2\nMpiDefault=none\n"
                         << "JobAcctGatherType=jobacct_gather/none\n"
                         << "AccountingStorageType=accounting_storage/none\n"
                         << "JobCompType=jobcomp/none\n"
                         << "KillWait=10\nInactiveLimit=0\n"
                         << "NodeName=" << node << " NodeAddr=127.0.0.1 CPUs=" << cpus
                         << " State=UNKNOWN\n"
                         << "PartitionName=gonio Nodes=" << node
                         << " Default=YES MaxTime=INFINITE State=UP\n";
    env_ = {"SLURM_CONF=" + conf_};
    slurmctld_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{FindProgram("slurmctld"), "-D", "-i", "-f", conf_},
        d + "/slurmctld", env_);
    slurmd_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{FindProgram("slurmd"), "-D", "-f", conf_, "-N", node},
        d + "/slurmd", env_);
    const bool idle = WaitUntil(
        [&] {
          return Trim(Slurm({"sinfo", "-h", "-o", "%T"}).out) == "idle";
        },
        60);
    if (!idle) {
      GTEST_SKIP() << "the Slurm daemons do not come up here:\n--- slurmctld ---\n"
                   << test_common::ReadFile(d + "/slurmctld.log") << "\n--- slurmd ---\n"
                   << test_common::ReadFile(d + "/slurmd.log") << slurmd_->Stderr();
    }
  }

  void TearDown() override {
    if (slurmctld_ != nullptr) {
      Slurm({"scancel", "--full", "--quiet", "--user=root"});
      WaitUntil([&] { return Trim(Slurm({"squeue", "-h"}).out).empty(); }, 20);
    }
    KillTaggedProcesses();
    coordinator_.reset();
    slurmd_.reset();
    slurmctld_.reset();
    KillTaggedProcesses();  // anything slurmstepd still held
    munged_.reset();
    dir_.reset();
  }

  CommandResult Slurm(std::vector<std::string> argv) {
    argv[0] = FindProgram(argv[0]);
    return RunCommand(argv, 30, env_);
  }

  // The workers Slurm started carry GONIO_TEST_TAG=tag_ in their environment: stop exactly those
  // (by pid) if Slurm did not.
  void KillTaggedProcesses() {
    const std::string marker = "GONIO_TEST_TAG=" + tag_;
    for (const auto& e : fs::directory_iterator("/proc")) {
      const std::string name = e.path().filename();
      if (name.find_first_not_of("0123456789") != std::string::npos) continue;
      const std::string environ = test_common::ReadFile(e.path().string() + "/environ");
      if (environ.find(marker) == std::string::npos) continue;
      const pid_t pid = std::stoi(name);
      if (pid != ::getpid()) ::kill(pid, SIGKILL);
    }
  }

  // `exports`: more NAME=VALUE for the script, comma first (",GONIO_EXIT_WHEN_IDLE=3").
  std::string SubmitWorkers(int count, const std::string& exports = "") {
    CommandResult r = Slurm({"sbatch", "--parsable", "--array=0-" + std::to_string(count - 1),
                             "--cpus-per-task=1", "--output=" + dir_->path() + "/worker-%A_%a.log",
                             "--export=ALL,GONIO_COORDINATOR=" + address_ +
                                 ",GONIO_WORKER=" + test_common::BinaryPath("gonio-worker") +
                                 ",GONIO_TEST_TAG=" + tag_ + exports,
                             test_common::SourcePath("deploy/slurm/gonio-workers.sbatch")});
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    return Trim(r.out);
  }

  std::string Submit(const std::vector<std::string>& plan,
                     const std::string& material = "thin-film-310.5") {
    std::vector<std::string> args = {"submit", material, "--coordinator", address_};
    args.insert(args.end(), plan.begin(), plan.end());
    CommandResult r = Gonio(args);
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    return Trim(r.out);
  }

  std::string WorkerLogs(const std::string& array_job) {
    std::string all;
    for (int i = 0; i < 2; ++i) {
      all += test_common::ReadFile(dir_->path() + "/worker-" + array_job + "_" + std::to_string(i) +
                                   ".log");
    }
    return all;
  }

  std::unique_ptr<TempDir> dir_;
  std::string tag_, munge_socket_, conf_, address_;
  std::vector<std::string> env_;
  std::unique_ptr<BackgroundProcess> munged_, slurmctld_, slurmd_, coordinator_;
};

TEST_F(SlurmTest, SbatchWorkersRunAJobAndScancelHandsTasksBack) {
  address_ = "127.0.0.1:" + std::to_string(test_common::FreePort());
  coordinator_ = StartCoordinatorProcess(address_, dir_->path() + "/data",
                                         dir_->path() + "/coordinator", {"--lease-seconds", "30"});
  coordinator_->WaitForStdoutLine("listening on ");
  JobClient jobs(address_);

  const std::string array = SubmitWorkers(2);
  ASSERT_FALSE(array.empty());
  // Both array tasks registered, named after the job and task ids.
  ASSERT_TRUE(WaitUntil(
      [&] {
        int named = 0;
        for (const proto::WorkerInfo& w : jobs.Workers()) {
          named += w.name() == "slurm-" + array + "-0" || w.name() == "slurm-" + array + "-1";
        }
        return named == 2;
      },
      60))
      << WorkerLogs(array) << test_common::ReadFile(dir_->path() + "/slurmd.log");

  const std::string first = Submit({"--theta", "0,20,40,60", "--rays", "2000"});
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(first).state() == proto::SUCCEEDED; }, 120))
      << jobs.Get(first).error() << WorkerLogs(array);

  // A second job, long enough to cancel in its middle: a rough interface, traced ray by ray (a
  // flat film's task reuses one ray tree and ends in a fraction of a second).
  const std::string second =
      Submit({"--theta", "0,10,20,30,40,50,60,70", "--rays", "30000"}, "rough-interface-1.5");
  ASSERT_TRUE(WaitUntil(
      [&] {
        const proto::JobStatus st = jobs.Get(second);
        return st.tasks_done() >= 1 && st.tasks_running() == 2;
      },
      120))
      << WorkerLogs(array);
  ASSERT_EQ(Slurm({"scancel", array}).exit_code, 0);
  ASSERT_TRUE(WaitUntil(
      [&] {
        return Trim(Slurm({"squeue", "-h"}).out).empty();
      },
      30))
      << Slurm({"squeue"}).out;
  // Handed back, not left to a 30 s lease: nothing runs, the job waits for a worker.
  proto::JobStatus st;
  ASSERT_TRUE(WaitUntil([&] { return (st = jobs.Get(second)).tasks_running() == 0; }, 5))
      << WorkerLogs(array);
  EXPECT_EQ(st.state(), proto::RUNNING);
  ASSERT_LT(st.tasks_done(), st.tasks_total()) << "job finished before the scancel";
  const uint32_t left = st.tasks_total() - st.tasks_done();
  const std::string logs = WorkerLogs(array);
  EXPECT_NE(logs.find("handed back"), std::string::npos) << logs;
  EXPECT_NE(coordinator_->Stderr().find("handed back by worker"), std::string::npos);

  // A worker started afterwards finishes every task that was left.
  auto after = StartWorkerProcess(address_, "after-scancel", dir_->path() + "/after");
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(second).state() == proto::SUCCEEDED; }, 180))
      << jobs.Get(second).error() << after->Stderr();
  uint64_t by_after = 0;
  for (const proto::WorkerInfo& w : jobs.Workers()) {
    if (w.name() == "after-scancel") by_after = w.tasks_completed();
  }
  EXPECT_EQ(by_after, left);
}

// Issue 27: workers never exited when the queue drained. The sbatch runs them with
// --exit-when-idle (GONIO_EXIT_WHEN_IDLE seconds): after the job, both array tasks end by
// themselves, exit 0, and Slurm's queue is empty, with no scancel.
TEST_F(SlurmTest, SbatchWorkersExitWhenTheQueueDrains) {
  address_ = "127.0.0.1:" + std::to_string(test_common::FreePort());
  coordinator_ = StartCoordinatorProcess(address_, dir_->path() + "/data",
                                         dir_->path() + "/coordinator", {"--lease-seconds", "30"});
  coordinator_->WaitForStdoutLine("listening on ");
  JobClient jobs(address_);
  const std::string job = Submit({"--theta", "0,20,40,60", "--rays", "2000"});
  const std::string array = SubmitWorkers(2, ",GONIO_EXIT_WHEN_IDLE=4");
  ASSERT_FALSE(array.empty());
  ASSERT_TRUE(WaitUntil([&] { return jobs.Get(job).state() == proto::SUCCEEDED; }, 120))
      << jobs.Get(job).error() << WorkerLogs(array)
      << test_common::ReadFile(dir_->path() + "/slurmd.log");
  const auto drained = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitUntil(
      [&] {
        return Trim(Slurm({"squeue", "-h"}).out).empty();
      },
      60))
      << Slurm({"squeue"}).out << WorkerLogs(array);
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - drained).count();
  std::printf("both Slurm workers exited %.1f s after the queue drained (--exit-when-idle 4)\n", s);
  const std::string logs = WorkerLogs(array);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NE(logs.find("slurm-" + array + "-" + std::to_string(i) + ": no task for 4 s; exiting"),
              std::string::npos)
        << logs;
  }
  EXPECT_EQ(logs.find("handed back"), std::string::npos) << logs;
}

}  // namespace
}  // namespace gonio
