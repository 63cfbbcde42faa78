// What the deploy tests share: starting the coordinator and workers as processes (optionally
// inside a network namespace), the `gonio` CLI, and a JobService client for job status.
#ifndef GONIO_TESTS_DEPLOY_DEPLOY_UTIL_H_
#define GONIO_TESTS_DEPLOY_DEPLOY_UTIL_H_

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "process.h"

namespace gonio::deploy_test {

using test_common::BackgroundProcess;
using test_common::BinaryPath;

// argv run inside network namespace `netns` (empty: here).
inline std::vector<std::string> InNamespace(const std::string& netns,
                                            std::vector<std::string> argv) {
  if (netns.empty()) return argv;
  std::vector<std::string> out = {test_common::FindProgram("ip"), "netns", "exec", netns};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

inline std::unique_ptr<BackgroundProcess> StartCoordinatorProcess(
    const std::string& listen, const std::string& data_dir, const std::string& log_prefix,
    const std::vector<std::string>& extra = {}, const std::string& netns = "") {
  std::vector<std::string> argv = {BinaryPath("gonio-coordinator"), "--listen", listen,
                                   "--data-dir", data_dir};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<BackgroundProcess>(InNamespace(netns, argv), log_prefix);
}

inline std::unique_ptr<BackgroundProcess> StartWorkerProcess(const std::string& coordinator,
                                                             const std::string& name,
                                                             const std::string& log_prefix,
                                                             const std::string& netns = "") {
  return std::make_unique<BackgroundProcess>(
      InNamespace(netns, {BinaryPath("gonio-worker"), "--coordinator", coordinator, "--threads",
                          "1", "--name", name}),
      log_prefix);
}

// `gonio ARGS...`, run here (not in a namespace).
inline test_common::CommandResult Gonio(const std::vector<std::string>& args,
                                        double timeout_seconds = 300,
                                        const std::string& netns = "") {
  std::vector<std::string> argv = {BinaryPath("gonio")};
  argv.insert(argv.end(), args.begin(), args.end());
  return test_common::RunCommand(InNamespace(netns, argv), timeout_seconds);
}

class JobClient {
 public:
  explicit JobClient(const std::string& address)
      : stub_(proto::JobService::NewStub(
            grpc::CreateChannel(address, grpc::InsecureChannelCredentials()))) {}

  // The job's status; state JOB_STATE_UNSPECIFIED when the call fails (coordinator away).
  proto::JobStatus Get(const std::string& job_id) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    proto::GetJobRequest req;
    req.set_job_id(job_id);
    proto::JobStatus st;
    if (!stub_->Get(&ctx, req, &st).ok()) return proto::JobStatus();
    return st;
  }
  std::vector<proto::WorkerInfo> Workers() {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    proto::ListWorkersResponse resp;
    if (!stub_->ListWorkers(&ctx, proto::ListWorkersRequest(), &resp).ok()) return {};
    return {resp.workers().begin(), resp.workers().end()};
  }

 private:
  std::unique_ptr<proto::JobService::Stub> stub_;
};

inline std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace gonio::deploy_test

#endif  // GONIO_TESTS_DEPLOY_DEPLOY_UTIL_H_
