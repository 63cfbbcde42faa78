#include "delete_command.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "json_writer.h"
#include "remote_command.h"

namespace gonio::client::internal {
namespace {

struct DeleteFlags {
  RemoteFlags remote;
  std::vector<std::string> jobs;
};

// Deletes each job in turn; stops at the first that cannot be deleted (naming it), so a typo in
// a list does not go unnoticed behind the rest.
absl::Status RunDelete(const DeleteFlags& f) {
  absl::StatusOr<std::unique_ptr<proto::JobService::Stub>> jobs = JobStub(f.remote);
  if (!jobs.ok()) return jobs.status();
  std::vector<std::string> deleted;
  for (const std::string& id : f.jobs) {
    proto::DeleteJobRequest request;
    request.set_job_id(id);
    proto::DeleteJobResponse response;
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    absl::Status s = RpcResult((*jobs)->Delete(&context, request, &response), f.remote);
    if (!s.ok()) return absl::Status(s.code(), absl::StrCat("delete ", id, ": ", s.message()));
    deleted.push_back(id);
    if (!f.remote.json) std::printf("job %s deleted\n", id.c_str());
  }
  if (f.remote.json) {
    std::string out = "{\"deleted\":[";
    for (size_t i = 0; i < deleted.size(); ++i) {
      absl::StrAppend(&out, i ? "," : "", JsonString(deleted[i]));
    }
    std::printf("%s]}\n", out.c_str());
  }
  return absl::OkStatus();
}

}  // namespace

void AddDeleteCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<DeleteFlags>();
  CLI::App* cmd = app->add_subcommand(
      "delete", "remove finished jobs and their databases from the coordinator (owner or admin)");
  cmd->add_option("JOB", f->jobs, "job ids (SUCCEEDED, FAILED or CANCELLED; cancel others first)")
      ->required();
  AddRemoteFlags(cmd, &f->remote);
  cmd->footer("Example:\n  gonio delete j-0123456789ab j-ba9876543210 --coordinator host:50051");
  cmd->callback([f, select] { select([f] { return RunDelete(*f); }); });
}

}  // namespace gonio::client::internal
