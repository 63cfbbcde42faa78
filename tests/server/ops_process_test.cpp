// Issue 13's operations items on real processes (gonio-coordinator, gonio-worker, gonio) on
// 127.0.0.1: the Prometheus page followed through a job with a real worker, priorities in the
// lease order, `gonio logs` and `gonio priority` on the command line, and who may read whose logs.
#include <chrono>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/service.pb.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using test_common::WaitUntil;
using ::testing::HasSubstr;

struct Coordinator {
  std::unique_ptr<BackgroundProcess> process;
  std::string address;
  int metrics_port = 0;
};

Coordinator StartCoordinator(const TempDir& dir, std::vector<std::string> extra = {}) {
  std::vector<std::string> argv = {BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                                   "--data-dir", dir.File("data")};
  argv.insert(argv.end(), extra.begin(), extra.end());
  Coordinator c;
  c.process = std::make_unique<BackgroundProcess>(argv, dir.File("coordinator"));
  c.address = c.process->WaitForStdoutLine("listening on ", 60);
  for (const std::string& e : extra) {
    if (e == "--metrics-listen") {
      const std::string m = c.process->WaitForStdoutLine("metrics on ", 60);
      c.metrics_port = std::stoi(m.substr(m.rfind(':') + 1));
    }
  }
  return c;
}

std::unique_ptr<BackgroundProcess> StartWorker(const TempDir& dir, const Coordinator& c,
                                               const std::string& name) {
  return std::make_unique<BackgroundProcess>(
      std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", c.address, "--threads",
                               "1", "--name", name},
      dir.File(name));
}

CommandResult Gonio(std::vector<std::string> args, const Coordinator& c,
                    const std::string& token = "") {
  args.insert(args.begin(), BinaryPath("gonio"));
  args.push_back("--coordinator");
  args.push_back(c.address);
  std::vector<std::string> env;
  if (!token.empty()) env.push_back("GONIO_TOKEN=" + token);
  return RunCommand(args, 120, env);
}

std::string SubmitJob(const Coordinator& c, const std::string& theta, const std::string& rays,
                      const std::string& priority = "", const std::string& token = "") {
  std::vector<std::string> args = {"submit", "thin-film-310.5", "--theta", theta, "--rays", rays};
  if (!priority.empty()) {
    args.push_back("--priority");
    args.push_back(priority);
  }
  const CommandResult r = Gonio(args, c, token);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  std::string id = r.out;
  while (!id.empty() && (id.back() == '\n' || id.back() == ' ')) id.pop_back();
  return id;
}

template <typename Message>
Message FromJson(const std::string& json) {
  Message m;
  const auto s = google::protobuf::util::JsonStringToMessage(json, &m);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\n" << json;
  return m;
}

proto::JobStatus JobStatus(const Coordinator& c, const std::string& job) {
  const CommandResult r = Gonio({"status", job, "--json"}, c);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  return FromJson<proto::JobStatus>(r.out);
}

bool WaitSucceeded(const Coordinator& c, const std::string& job, double seconds) {
  return WaitUntil([&] { return JobStatus(c, job).state() == proto::SUCCEEDED; }, seconds);
}

// One scrape of /metrics: series name with labels -> value, after checking the exposition:
// every line a comment or `name{labels} value`, a HELP and a TYPE before each family's samples.
struct Scrape {
  std::map<std::string, double> values;
  std::string text;
  double at(const std::string& series) const {
    auto it = values.find(series);
    return it == values.end() ? -1.0 : it->second;
  }
  // A labelled counter shows up with its first increment: absent is 0.
  double count(const std::string& series) const { return values.count(series) ? at(series) : 0; }
};

Scrape ScrapeMetrics(int port) {
  Scrape out;
  httplib::Client http("127.0.0.1", port);
  http.set_connection_timeout(10);
  http.set_read_timeout(30);
  httplib::Result res = http.Get("/metrics");
  EXPECT_TRUE(res) << "no answer from /metrics on port " << port;
  if (!res) return out;
  EXPECT_EQ(res->status, 200);
  EXPECT_THAT(res->get_header_value("Content-Type"), HasSubstr("version=0.0.4"));
  out.text = res->body;
  static const std::regex sample(
      R"(([a-zA-Z_:][a-zA-Z0-9_:]*)((\{[a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*")"
      R"((,[a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*")*\})?) (NaN|[+-]Inf|[-+]?[0-9.]+([eE][-+]?[0-9]+)?))");
  static const std::regex meta(R"(# (HELP|TYPE) ([a-zA-Z_:][a-zA-Z0-9_:]*) (.+))");
  std::map<std::string, std::string> types;
  std::set<std::string> helps;
  std::istringstream in(out.text);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (!line.empty() && line[0] == '#') {
      EXPECT_TRUE(std::regex_match(line, m, meta)) << line;
      if (m[1] == "HELP") helps.insert(m[2]);
      if (m[1] == "TYPE") types[m[2]] = m[3];
      continue;
    }
    if (!std::regex_match(line, m, sample)) {
      ADD_FAILURE() << "not a sample line: '" << line << "'";
      continue;
    }
    std::string family = m[1];
    for (const std::string suffix : {"_bucket", "_sum", "_count"}) {
      if (family.size() > suffix.size() &&
          family.compare(family.size() - suffix.size(), suffix.size(), suffix) == 0) {
        const std::string base = family.substr(0, family.size() - suffix.size());
        if (types[base] == "histogram") family = base;
      }
    }
    EXPECT_TRUE(types.count(family) && helps.count(family)) << "no HELP/TYPE before " << line;
    out.values[std::string(m[1]) + std::string(m[2])] = std::stod(m[7]);
  }
  return out;
}

// Must show (issue 13): the queue depth falls to 0 and the task counter ends at the job's task
// count, scraped before, during and after a job run by a real worker.
TEST(OpsProcess, MetricsFollowAJobRunByARealWorker) {
  TempDir dir("gonio-ops");
  const Coordinator c = StartCoordinator(dir, {"--metrics-listen", "127.0.0.1:0"});
  ASSERT_GT(c.metrics_port, 0);
  constexpr int kTasks = 6;
  const std::string job = SubmitJob(c, "0,15,30,45,60,75", "300000");
  Scrape before = ScrapeMetrics(c.metrics_port);
  EXPECT_EQ(before.at("gonio_queued_tasks"), kTasks) << before.text;
  EXPECT_EQ(before.at("gonio_jobs{state=\"QUEUED\"}"), 1);
  EXPECT_EQ(before.at("gonio_leased_tasks"), 0);
  EXPECT_EQ(before.at("gonio_jobs_submitted_total"), 1);
  EXPECT_EQ(before.at("gonio_rpc_seconds_count{method=\"JobService/Submit\",code=\"OK\"}"), 1);

  auto worker = StartWorker(dir, c, "metrics-worker");
  std::vector<double> depths = {before.at("gonio_queued_tasks")};
  std::vector<double> succeeded_counts = {0};
  bool saw_running = false;
  Scrape last;
  ASSERT_TRUE(WaitUntil(
      [&] {
        last = ScrapeMetrics(c.metrics_port);
        depths.push_back(last.at("gonio_queued_tasks"));
        succeeded_counts.push_back(last.count("gonio_attempts_total{outcome=\"succeeded\"}"));
        if (last.at("gonio_jobs{state=\"RUNNING\"}") == 1) saw_running = true;
        // Every task is queued, leased or done: the gauges come from one read of the store, and
        // an accepted result is counted before the store shows it done.
        const double open = last.at("gonio_queued_tasks") + last.at("gonio_leased_tasks");
        EXPECT_LE(open, kTasks) << last.text;
        EXPECT_GE(open + last.count("gonio_attempts_total{outcome=\"succeeded\"}"), kTasks)
            << last.text;
        return last.at("gonio_jobs{state=\"SUCCEEDED\"}") == 1;
      },
      600))
      << last.text << worker->Stderr();
  EXPECT_TRUE(saw_running) << "no scrape while the job ran";
  // The queue only drains (one worker, no failures), down to 0; the attempt counter only grows.
  for (size_t i = 1; i < depths.size(); ++i) {
    EXPECT_LE(depths[i], depths[i - 1]) << "scrape " << i;
    EXPECT_GE(succeeded_counts[i], succeeded_counts[i - 1]) << "scrape " << i;
  }
  EXPECT_EQ(depths.back(), 0);
  // The merge's and the last Complete call's timings are recorded just after the job shows
  // SUCCEEDED (the call's interceptor ends after its response): wait for them, then check every
  // figure exactly.
  Scrape after;
  test_common::WaitUntil(
      [&] {
        after = ScrapeMetrics(c.metrics_port);
        return after.count("gonio_merge_seconds_count{result=\"ok\"}") >= 1 &&
               after.count(
                   "gonio_rpc_seconds_count{method=\"WorkerService/Complete\",code=\"OK\"}") >=
                   kTasks;
      },
      30);
  EXPECT_EQ(after.at("gonio_queued_tasks"), 0) << after.text;
  EXPECT_EQ(after.at("gonio_leased_tasks"), 0);
  EXPECT_EQ(after.at("gonio_attempts_total{outcome=\"succeeded\"}"), kTasks) << after.text;
  EXPECT_EQ(after.at("gonio_task_seconds_count"), kTasks);
  EXPECT_GT(after.at("gonio_task_seconds_sum"), 0);
  EXPECT_EQ(after.at("gonio_leases_total"), kTasks);
  EXPECT_EQ(after.at("gonio_lease_expiries_total"), 0);
  EXPECT_EQ(after.at("gonio_merge_seconds_count{result=\"ok\"}"), 1);
  EXPECT_EQ(after.at("gonio_rpc_seconds_count{method=\"WorkerService/Complete\",code=\"OK\"}"),
            kTasks);
  EXPECT_GE(after.at("gonio_rpc_seconds_count{method=\"WorkerService/Lease\",code=\"OK\"}"),
            kTasks);
  EXPECT_EQ(after.at("gonio_jobs{state=\"SUCCEEDED\"}"), 1);
  EXPECT_EQ(after.at("gonio_jobs{state=\"RUNNING\"}"), 0);
}

TEST(OpsProcess, ANonLoopbackMetricsAddressNeedsInsecure) {
  TempDir dir("gonio-ops");
  BackgroundProcess p({BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir",
                       dir.File("data"), "--metrics-listen", "0.0.0.0:0"},
                      dir.File("coordinator"));
  const std::optional<int> code = p.WaitExit(60);
  ASSERT_TRUE(code.has_value()) << p.Stderr();
  EXPECT_NE(*code, 0);
  EXPECT_THAT(p.Stderr(), HasSubstr("--metrics-listen 0.0.0.0:0 is not loopback"));
}

// With one worker, a high-priority job submitted after a low one has all its tasks leased first;
// `gonio logs` shows the attempts.
TEST(OpsProcess, TheHighPriorityJobIsLeasedFirst) {
  TempDir dir("gonio-ops");
  const Coordinator c = StartCoordinator(dir);
  const std::string low = SubmitJob(c, "0,30,60", "2000", "-5");
  const std::string high = SubmitJob(c, "0,30,60", "2000", "50");
  const CommandResult st = Gonio({"status", high}, c);
  EXPECT_THAT(st.out, HasSubstr("priority  50"));
  auto worker = StartWorker(dir, c, "only-worker");
  ASSERT_TRUE(WaitSucceeded(c, low, 600)) << worker->Stderr();
  ASSERT_TRUE(WaitSucceeded(c, high, 60)) << worker->Stderr();

  auto logs_of = [&](const std::string& job) {
    const CommandResult r = Gonio({"logs", job, "--json"}, c);
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    return FromJson<proto::JobLogs>(r.out);
  };
  const proto::JobLogs lo = logs_of(low), hi = logs_of(high);
  ASSERT_EQ(lo.tasks_size(), 3);
  ASSERT_EQ(hi.tasks_size(), 3);
  int64_t high_last = 0, low_first = INT64_MAX;
  for (const proto::TaskLog& t : hi.tasks()) {
    ASSERT_EQ(t.attempts_size(), 1);
    EXPECT_EQ(t.attempts(0).outcome(), proto::ATTEMPT_SUCCEEDED);
    EXPECT_EQ(t.attempts(0).worker_name(), "only-worker");
    high_last = std::max(high_last, t.attempts(0).ended_unix_ms());
  }
  for (const proto::TaskLog& t : lo.tasks()) {
    ASSERT_EQ(t.attempts_size(), 1);
    low_first = std::min(low_first, t.attempts(0).started_unix_ms());
  }
  // One worker leases one task at a time: every high task ended before any low task started.
  EXPECT_LE(high_last, low_first);

  const CommandResult table = Gonio({"logs", high}, c);
  ASSERT_EQ(table.exit_code, 0) << table.Describe();
  EXPECT_THAT(table.out, HasSubstr("only-worker"));
  EXPECT_THAT(table.out, HasSubstr("succeeded"));
  EXPECT_THAT(table.out, HasSubstr("OUTCOME"));
}

TEST(OpsProcess, LogsAndPriorityOnTheCommandLine) {
  TempDir dir("gonio-ops");
  const Coordinator c = StartCoordinator(dir);
  const std::string job = SubmitJob(c, "0,30", "100");
  CommandResult r = Gonio({"logs", job}, c);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("(no attempt yet)"));
  EXPECT_THAT(r.out, HasSubstr("QUEUED"));

  r = Gonio({"logs", "j-000000000000"}, c);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("no job j-000000000000"));
  r = Gonio({"logs", job, "7"}, c);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("task: job " + job + " has 2 task(s)"));
  r = Gonio({"logs", job, "1", "--json"}, c);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_EQ(FromJson<proto::JobLogs>(r.out).tasks_size(), 1);

  r = Gonio({"submit", "thin-film-310.5", "--priority", "500"}, c);
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--priority: must be an integer in [-100, 100], got '500'"));
  r = Gonio({"priority", job, "-7"}, c);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("priority -7"));
  EXPECT_EQ(JobStatus(c, job).priority(), -7);
  EXPECT_THAT(Gonio({"status", job}, c).out, HasSubstr("priority  -7"));
  r = Gonio({"priority", job, "high"}, c);
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("PRIORITY: must be an integer"));
  r = Gonio({"priority", "j-000000000000", "3"}, c);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("j-000000000000"));
}

// With tokens, a client reads and re-prioritizes only its own jobs; an admin anyone's.
TEST(OpsProcess, OnlyTheOwnerOrAnAdminReadsLogsAndChangesPriorities) {
  TempDir dir("gonio-ops");
  const std::string alice = "a11ce00000000000000000000000000c",
                    bob = "b0b0000000000000000000000000000c",
                    root = "ad00000000000000000000000000000a",
                    worker = "w000000000000000000000000000000w";
  test_common::WriteFile(dir.File("tokens"), alice + " client alice\n" + bob + " client bob\n" +
                                                 root + " admin root\n" + worker + " worker w1\n");
  const Coordinator c = StartCoordinator(dir, {"--tokens", dir.File("tokens")});
  const std::string job = SubmitJob(c, "0", "100", "", alice);
  ASSERT_FALSE(job.empty());
  CommandResult r = Gonio({"logs", job}, c, alice);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"logs", job}, c, root);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"logs", job}, c, bob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not read the logs of job " + job + " of alice"));
  r = Gonio({"priority", job, "9"}, c, bob);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bob may not change the priority of job"));
  r = Gonio({"logs", job}, c, worker);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("may not call /gonio.proto.JobService/GetJobLogs"));
  r = Gonio({"logs", job}, c);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("no token"));
  r = Gonio({"priority", job, "9"}, c, root);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"priority", job, "8"}, c, alice);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
}

}  // namespace
}  // namespace gonio
