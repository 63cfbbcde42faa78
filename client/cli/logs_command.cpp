#include "logs_command.h"

#include <cstdio>
#include <ctime>
#include <memory>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "remote_command.h"
#include "terminal_text.h"

namespace gonio::client::internal {
namespace {

struct LogsFlags {
  RemoteFlags remote;
  std::string job;
  std::string task;  // empty: every task
};

// "2026-12-20 10:58:01.123" in UTC, "-" for 0.
std::string Time(int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const std::time_t secs = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return absl::StrFormat("%s.%03d", buf, static_cast<int>(unix_ms % 1000));
}

std::string Outcome(proto::AttemptOutcome o) {
  std::string name = proto::AttemptOutcome_Name(o);
  if (absl::StartsWith(name, "ATTEMPT_")) name = name.substr(8);
  return absl::AsciiStrToLower(name);
}

absl::Status RunLogs(const LogsFlags& f) {
  proto::GetJobLogsRequest request;
  request.set_job_id(f.job);
  if (!f.task.empty()) {
    uint32_t task = 0;
    if (!absl::SimpleAtoi(f.task, &task)) {
      return absl::InvalidArgumentError(
          absl::StrCat("TASK: '", f.task, "' is not a task index (0, 1, ...)"));
    }
    request.set_task(task);
  }
  absl::StatusOr<std::unique_ptr<proto::JobService::Stub>> jobs = JobStub(f.remote);
  if (!jobs.ok()) return jobs.status();
  proto::JobLogs logs;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcResult((*jobs)->GetJobLogs(&context, request, &logs), f.remote); !s.ok())
    return s;
  if (f.remote.json) return PrintMessageJson(logs);
  std::printf("job %s, UTC times\n", TerminalSafe(logs.job_id()).c_str());
  std::printf("%-5s %-15s %-6s %-3s %-30s %-23s %-23s %9s %-9s %s\n", "TASK", "INCIDENT", "STATE",
              "#", "WORKER", "STARTED", "ENDED", "SECONDS", "OUTCOME", "MESSAGE");
  for (const proto::TaskLog& t : logs.tasks()) {
    const std::string incident =
        absl::StrFormat("%g,%g", t.incident().theta_deg(), t.incident().phi_deg());
    if (t.attempts().empty()) {
      std::printf("%-5u %-15s %-6s %-3s %s\n", t.task_index(), incident.c_str(), t.state().c_str(),
                  "-", "(no attempt yet)");
      continue;
    }
    for (const proto::TaskAttempt& a : t.attempts()) {
      const std::string worker = TerminalSafe(
          a.worker_name().empty() ? a.worker_id()
                                  : absl::StrCat(a.worker_name(), " (", a.worker_id(), ")"));
      const std::string seconds =
          a.ended_unix_ms() > 0
              ? absl::StrFormat("%.3f", (a.ended_unix_ms() - a.started_unix_ms()) / 1000.0)
              : "-";
      std::printf("%-5u %-15s %-6s %-3u %-30s %-23s %-23s %9s %-9s %s\n", t.task_index(),
                  incident.c_str(), t.state().c_str(), a.attempt(), worker.c_str(),
                  Time(a.started_unix_ms()).c_str(), Time(a.ended_unix_ms()).c_str(),
                  seconds.c_str(), Outcome(a.outcome()).c_str(), TerminalSafe(a.message()).c_str());
    }
  }
  return absl::OkStatus();
}

}  // namespace

void AddLogsCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<LogsFlags>();
  CLI::App* cmd = app->add_subcommand(
      "logs",
      "each task's attempts: worker, start, end, outcome (succeeded, failed, expired, "
      "refused, cancelled, released) and message");
  cmd->add_option("JOB", f->job, "job id")->required();
  cmd->add_option("TASK", f->task, "only this task (its index)");
  AddRemoteFlags(cmd, &f->remote);
  cmd->footer("Example:\n  gonio logs j-0123456789ab --coordinator host:50051");
  cmd->callback([f, select] { select([f] { return RunLogs(*f); }); });
}

}  // namespace gonio::client::internal
