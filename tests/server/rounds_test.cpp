// Rounds of a target-error job as tasks (issue 31 item 2): real gonio-coordinator and
// gonio-worker processes on 127.0.0.1. The same command run embedded, on a coordinator with one
// worker and on one with two gives the same database bytes, the two workers having shared a
// direction's rays (each completed pieces of it), and the directions having needed several
// rounds; the coordinator joins a direction's pieces in ray order whatever order they land in.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::ReadFile;
using test_common::RunCommand;
using test_common::TempDir;

// paint-rough-3 at two directions from 1024 rays: 0.08 takes each through three rounds or more
// (1024 rays, then pieces of 1024 rays each: several in a round, for two workers to share); 4
// bins keep it short.
const std::vector<std::string> kPlan = {"paint-rough-3", "--theta",       "0,50",
                                        "--rays",        "1024",          "--target-error",
                                        "0.08",          "--wavelengths", "4"};

CommandResult Gonio(std::vector<std::string> args) {
  args.insert(args.begin(), BinaryPath("gonio"));
  return RunCommand(args, 120);
}

struct FarmRun {
  std::string bytes;
  std::vector<std::string> worker_logs;
  std::string job;
};

// The plan on a coordinator with `workers` one-thread workers: submit, watch, download.
FarmRun OnCoordinator(const TempDir& dir, const std::string& name, int workers) {
  FarmRun run;
  const std::string data = dir.File(name);
  BackgroundProcess coordinator(
      {BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir", data},
      data + "-coordinator");
  const std::string address = coordinator.WaitForStdoutLine("listening on ", 30);
  std::vector<std::unique_ptr<BackgroundProcess>> ws;
  for (int w = 0; w < workers; ++w) {
    ws.push_back(std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address, "--threads",
                                 "1", "--name", "w" + std::to_string(w)},
        data + "-w" + std::to_string(w)));
  }
  std::vector<std::string> submit = {"submit"};
  submit.insert(submit.end(), kPlan.begin(), kPlan.end());
  submit.insert(submit.end(), {"--coordinator", address});
  const CommandResult s = Gonio(submit);
  EXPECT_EQ(s.exit_code, 0) << s.Describe();
  std::smatch m;
  const std::string out = s.out;
  if (!std::regex_search(out, m, std::regex("j-[0-9a-f]+"))) return run;
  run.job = m.str();
  const CommandResult w = Gonio({"watch", run.job, "--coordinator", address});
  EXPECT_EQ(w.exit_code, 0) << w.Describe();
  const CommandResult d =
      Gonio({"download", run.job, "-o", data + ".db", "--coordinator", address});
  EXPECT_EQ(d.exit_code, 0) << d.Describe();
  run.bytes = ReadFile(data + ".db");
  for (auto& p : ws) run.worker_logs.push_back(p->Stderr() + p->Stdout());
  return run;
}

TEST(TargetErrorRounds, TwoWorkersOneWorkerAndEmbeddedGiveTheSameBytes) {
  TempDir dir("gonio-rounds");
  std::vector<std::string> run = {"run"};
  run.insert(run.end(), kPlan.begin(), kPlan.end());
  run.insert(run.end(), {"-o", dir.File("embedded.db")});
  const CommandResult e = Gonio(run);
  ASSERT_EQ(e.exit_code, 0) << e.Describe();
  const std::string embedded = ReadFile(dir.File("embedded.db"));
  ASSERT_FALSE(embedded.empty());

  // Several rounds: a direction ends past its first round's 1024 rays.
  const CommandResult info = Gonio({"info", dir.File("embedded.db"), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  std::set<long> rays;
  const std::string text = info.out;
  const std::regex ray_re("\"rays\": *([0-9]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), ray_re);
       it != std::sregex_iterator(); ++it) {
    rays.insert(std::stol((*it)[1]));
  }
  ASSERT_FALSE(rays.empty()) << info.out;
  EXPECT_GE(*rays.rbegin(), 4096) << info.out;

  const FarmRun one = OnCoordinator(dir, "one", 1);
  const FarmRun two = OnCoordinator(dir, "two", 2);
  ASSERT_FALSE(one.bytes.empty());
  ASSERT_FALSE(two.bytes.empty());
  EXPECT_TRUE(one.bytes == embedded) << "one worker's database differs from the embedded run's";
  EXPECT_TRUE(two.bytes == embedded) << "two workers' database differs from the embedded run's";

  // Both workers completed pieces of one direction (its task index in their "done" lines).
  ASSERT_EQ(two.worker_logs.size(), 2u);
  bool shared = false;
  for (int d = 0; d < 2; ++d) {
    const std::string done = "task " + two.job + "/" + std::to_string(d) + " done";
    shared |= two.worker_logs[0].find(done) != std::string::npos &&
              two.worker_logs[1].find(done) != std::string::npos;
  }
  EXPECT_TRUE(shared) << two.worker_logs[0] << "\n---\n" << two.worker_logs[1];
}

}  // namespace
}  // namespace gonio
