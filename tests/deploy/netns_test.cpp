// Three hosts in network namespaces (issue 14): a coordinator namespace and two worker
// namespaces, joined by veth links with addresses of the test's own (10.231.1.0/24 and
// 10.231.2.0/24, which exist only inside the namespaces this test creates). A job runs across
// them; one worker's link is cut (`ip link set ... down`) while it traces a task; its lease
// expires, the other worker does the task, the link comes back, and the cut worker's late
// completion is refused and logged. The job's database is byte-identical to an embedded run.
// Needs root (ip netns); skipped with a message otherwise. Namespaces and processes are removed
// in TearDown, which gtest runs when the test fails too; stale namespaces of a killed earlier run
// are removed in SetUp.
#include <signal.h>
#include <unistd.h>

#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "deploy_util.h"
#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

using deploy_test::Gonio;
using deploy_test::StartCoordinatorProcess;
using deploy_test::StartWorkerProcess;
using deploy_test::Trim;
using test_common::BackgroundProcess;
using test_common::CommandResult;
using test_common::FindProgram;
using test_common::RunCommand;
using test_common::TempDir;
using test_common::WaitUntil;

constexpr char kPrefix[] = "gonio-t";

class NetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ip_ = FindProgram("ip");
    if (ip_.empty()) GTEST_SKIP() << "no `ip` (Debian package iproute2)";
    if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
    RemoveStaleNamespaces();
    const std::string tag = std::to_string(::getpid());
    coord_ns_ = std::string(kPrefix) + "-c-" + tag;
    w1_ns_ = std::string(kPrefix) + "-a-" + tag;
    w2_ns_ = std::string(kPrefix) + "-b-" + tag;
    for (const std::string& ns : {coord_ns_, w1_ns_, w2_ns_}) {
      CommandResult r = Ip({"netns", "add", ns});
      if (r.exit_code != 0) {
        GTEST_SKIP() << "cannot create network namespaces here: " << r.Describe();
      }
      created_.push_back(ns);
      ASSERT_EQ(Ip({"-n", ns, "link", "set", "lo", "up"}).exit_code, 0);
    }
    // The veth pairs are created inside the namespaces: nothing appears on the host.
    Link(w1_ns_, "vc1", "vw1", "10.231.1");
    Link(w2_ns_, "vc2", "vw2", "10.231.2");
  }

  void TearDown() override {
    // Processes first (they run inside the namespaces), then the namespaces.
    for (auto& p : processes_) p.reset();
    for (const std::string& ns : created_) Ip({"netns", "del", ns});
  }

  CommandResult Ip(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {ip_};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv, 30);
  }

  // A veth pair: coordinator side `near` (.1), worker side `far` (.2) in worker_ns.
  void Link(const std::string& worker_ns, const std::string& near, const std::string& far,
            const std::string& net) {
    ASSERT_EQ(Ip({"-n", coord_ns_, "link", "add", near, "type", "veth", "peer", "name", far,
                  "netns", worker_ns})
                  .exit_code,
              0);
    ASSERT_EQ(Ip({"-n", coord_ns_, "addr", "add", net + ".1/24", "dev", near}).exit_code, 0);
    ASSERT_EQ(Ip({"-n", worker_ns, "addr", "add", net + ".2/24", "dev", far}).exit_code, 0);
    ASSERT_EQ(Ip({"-n", coord_ns_, "link", "set", near, "up"}).exit_code, 0);
    ASSERT_EQ(Ip({"-n", worker_ns, "link", "set", far, "up"}).exit_code, 0);
  }

  // Namespaces of an earlier run of this test whose process is gone (killed, so no TearDown).
  void RemoveStaleNamespaces() {
    CommandResult r = Ip({"netns", "list"});
    std::regex name(std::string("^(") + kPrefix + "-[cab]-([0-9]+))");
    std::istringstream lines(r.out);
    std::string line;
    while (std::getline(lines, line)) {
      std::smatch m;
      if (!std::regex_search(line, m, name)) continue;
      const pid_t pid = std::stoi(m[2]);
      if (::kill(pid, 0) != 0) Ip({"netns", "del", m[1]});
    }
  }

  BackgroundProcess* Keep(std::unique_ptr<BackgroundProcess> p) {
    processes_.push_back(std::move(p));
    return processes_.back().get();
  }

  // `gonio ARGS... --coordinator 127.0.0.1:50051` inside the coordinator's namespace.
  CommandResult Client(std::vector<std::string> args) {
    args.push_back("--coordinator");
    args.push_back("127.0.0.1:50051");
    return Gonio(args, 120, coord_ns_);
  }

  // A field of `gonio status JOB --json` (proto JSON; zero values are left out).
  std::string StatusField(const std::string& job, const std::string& field) {
    CommandResult r = Client({"status", job, "--json"});
    std::smatch m;
    std::regex re("\"" + field + "\"\\s*:\\s*\"?([A-Z0-9_]+)");
    if (std::regex_search(r.out, m, re)) return m[1];
    return "";
  }

  std::string ip_, coord_ns_, w1_ns_, w2_ns_;
  std::vector<std::string> created_;
  std::vector<std::unique_ptr<BackgroundProcess>> processes_;
};

TEST_F(NetnsTest, AJobSurvivesACutLinkAndTheLateCompletionIsRefused) {
  TempDir dir("gonio-netns");
  BackgroundProcess* coordinator =
      Keep(StartCoordinatorProcess("0.0.0.0:50051", dir.File("data"), dir.File("coord"),
                                   {"--lease-seconds", "3", "--insecure"}, coord_ns_));
  coordinator->WaitForStdoutLine("listening on ");
  BackgroundProcess* w1 =
      Keep(StartWorkerProcess("10.231.1.1:50051", "host-a", dir.File("a"), w1_ns_));
  // The plan: tasks shorter than the 3 s lease but long enough for the cut to land mid-task. A
  // rough interface is traced ray by ray (a flat film's task reuses one ray tree and ends at once).
  const std::string material = "rough-interface-1.5";
  const std::vector<std::string> plan = {"--theta", "0,15,30,45,60", "--rays", "8000"};
  std::vector<std::string> submit = {"submit", material};
  submit.insert(submit.end(), plan.begin(), plan.end());
  CommandResult submitted = Client(submit);
  ASSERT_EQ(submitted.exit_code, 0) << submitted.Describe();
  const std::string job = Trim(submitted.out);

  // Host a has leased a task: cut its link while it traces.
  ASSERT_TRUE(w1->WaitForStderr("rays", 30)) << w1->Stderr() << coordinator->Stderr();
  ASSERT_EQ(Ip({"-n", w1_ns_, "link", "set", "vw1", "down"}).exit_code, 0);
  BackgroundProcess* w2 =
      Keep(StartWorkerProcess("10.231.2.1:50051", "host-b", dir.File("b"), w2_ns_));
  // The coordinator gives up on host a's lease and host b takes the task over.
  ASSERT_TRUE(coordinator->WaitForStderr("lease expired", 30))
      << coordinator->Stderr() << w1->Stderr();
  // Host a finished tracing behind the cut link meanwhile (host b has done a task of the same
  // size since): its completion waits for the link, and no heartbeat told it the lease is gone.
  ASSERT_TRUE(w2->WaitForStderr(" done: ", 60)) << w2->Stderr();
  ASSERT_EQ(Ip({"-n", w1_ns_, "link", "set", "vw1", "up"}).exit_code, 0);
  // Back online, host a delivers the result of the lease it lost: refused, and logged by both.
  EXPECT_TRUE(w1->WaitForStderr("completion not accepted", 90)) << w1->Stderr();
  EXPECT_TRUE(coordinator->WaitForStderr("ignored a late or duplicate completion", 30))
      << coordinator->Stderr();

  ASSERT_TRUE(WaitUntil([&] { return StatusField(job, "state") == "SUCCEEDED"; }, 180))
      << StatusField(job, "state") << coordinator->Stderr() << w2->Stderr();
  CommandResult downloaded = Client({"download", job, "-o", dir.File("job.db")});
  ASSERT_EQ(downloaded.exit_code, 0) << downloaded.Describe();
  std::vector<std::string> run = {"run", material, "-q", "-o", dir.File("embedded.db")};
  run.insert(run.end(), plan.begin(), plan.end());
  CommandResult embedded = Gonio(run);
  ASSERT_EQ(embedded.exit_code, 0) << embedded.Describe();
  EXPECT_TRUE(test_common::ReadFile(dir.File("job.db")) ==
              test_common::ReadFile(dir.File("embedded.db")))
      << "the job's database differs from an embedded run of the same material, plan and seed";
}

}  // namespace
}  // namespace gonio
