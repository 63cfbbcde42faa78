#include "priority_command.h"

#include <cstdio>
#include <memory>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "gonio/proto/priority.h"
#include "remote_command.h"

namespace gonio::client::internal {
namespace {

struct PriorityFlags {
  RemoteFlags remote;
  std::string job;
  std::string priority;  // parsed here, so "-5" is a value and not a flag
};

absl::Status RunPriority(const PriorityFlags& f) {
  absl::StatusOr<int> priority = ParsePriority("PRIORITY", f.priority);
  if (!priority.ok()) return priority.status();
  absl::StatusOr<std::unique_ptr<proto::JobService::Stub>> jobs = JobStub(f.remote);
  if (!jobs.ok()) return jobs.status();
  proto::SetPriorityRequest request;
  request.set_job_id(f.job);
  request.set_priority(*priority);
  proto::JobStatus status;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcResult((*jobs)->SetPriority(&context, request, &status), f.remote);
      !s.ok())
    return s;
  if (f.remote.json) return PrintMessageJson(status);
  std::printf("job %s %s, priority %d\n", status.job_id().c_str(),
              proto::JobState_Name(status.state()).c_str(), status.priority());
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<int> ParsePriority(const std::string& flag, const std::string& text) {
  int v = 0;
  if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(text), &v) || v < proto::kMinJobPriority ||
      v > proto::kMaxJobPriority) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": must be an integer in [",
                                                   proto::kMinJobPriority, ", ",
                                                   proto::kMaxJobPriority, "], got '", text, "'"));
  }
  return v;
}

void AddPriorityCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<PriorityFlags>();
  CLI::App* cmd = app->add_subcommand(
      "priority",
      absl::StrCat("change a queued or running job's priority (", proto::kMinJobPriority, " to ",
                   proto::kMaxJobPriority, "; higher leases first, then the older job)"));
  cmd->add_option("JOB", f->job, "job id")->required();
  cmd->add_option("PRIORITY", f->priority, "the new priority")->required();
  AddRemoteFlags(cmd, &f->remote);
  cmd->footer(
      "Example:\n  gonio priority j-0123456789ab 50   # its tasks lease before those of priority "
      "0");
  cmd->callback([f, select] { select([f] { return RunPriority(*f); }); });
}

}  // namespace gonio::client::internal
