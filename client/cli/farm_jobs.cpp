#include "farm_jobs.h"

#include <cstdio>
#include <memory>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "gonio/client/remote.h"
#include "gonio/service.grpc.pb.h"
#include "progress.h"

namespace gonio::client::internal {

std::string NewSweepId() {
  std::random_device rd;
  return absl::StrFormat("s-%06x%06x", rd() & 0xffffff, rd() & 0xffffff);
}

absl::Status RunJobsOnCoordinator(const std::string& coordinator, const proto::SamplingPlan& plan,
                                  const std::string& sweep_id, const std::vector<FarmJob>& jobs,
                                  bool quiet) {
  std::shared_ptr<grpc::Channel> channel = MakeChannel(coordinator);
  auto service = proto::JobService::NewStub(channel);
  auto brdf = proto::BrdfService::NewStub(channel);
  std::vector<std::string> ids;
  for (const FarmJob& job : jobs) {
    proto::SubmitRequest request;
    *request.mutable_material() = job.material;
    *request.mutable_plan() = plan;
    request.set_sweep_id(sweep_id);
    proto::SubmitResponse response;
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    const grpc::Status s = service->Submit(&context, request, &response);
    if (!s.ok()) {
      return FromGrpc(s, absl::StrCat("coordinator at ", coordinator, ": submit of ", job.label));
    }
    ids.push_back(response.job_id());
    if (!quiet) {
      std::fprintf(stderr, "sweep %s: submitted %s: %s\n", sweep_id.c_str(),
                   response.job_id().c_str(), job.label.c_str());
    }
  }
  // One progress bar for the whole group: the tasks of every job, done over total.
  ProgressBar bar(stderr);
  std::vector<proto::JobStatus> latest(jobs.size());
  auto update = [&](size_t i, const proto::JobStatus& s) {
    latest[i] = s;
    proto::JobStatus sum;
    sum.set_job_id(sweep_id);
    sum.set_state(proto::RUNNING);
    for (const proto::JobStatus& l : latest) {
      sum.set_tasks_total(sum.tasks_total() + l.tasks_total());
      sum.set_tasks_done(sum.tasks_done() + l.tasks_done());
      sum.set_tasks_running(sum.tasks_running() + l.tasks_running());
    }
    if (!quiet) bar.Update(sum);
  };
  for (size_t i = 0; i < jobs.size(); ++i) {
    absl::StatusOr<proto::JobStatus> st =
        WatchJob(*service, ids[i], [&, i](const proto::JobStatus& s) { update(i, s); });
    if (!st.ok()) return st.status();
    if (st->state() != proto::SUCCEEDED) {
      return absl::AbortedError(absl::StrCat("job ", ids[i], " (", jobs[i].label, ") ended ",
                                             proto::JobState_Name(st->state()), ": ", st->error()));
    }
    absl::StatusOr<DownloadResult> d = DownloadDatabase(*brdf, ids[i], jobs[i].database);
    if (!d.ok()) return d.status();
  }
  bar.Finish();
  return absl::OkStatus();
}

}  // namespace gonio::client::internal
