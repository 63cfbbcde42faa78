#include "gonio/client/embedded.h"

#include <stdlib.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gonio/server/coordinator.h"
#include "gonio/worker/worker_loop.h"

namespace gonio::client {
namespace {

absl::StatusOr<std::string> MakeTempDir() {
  std::error_code ec;
  std::filesystem::path base = std::filesystem::temp_directory_path(ec);
  if (ec) base = "/tmp";
  std::string pattern = (base / "gonio-run-XXXXXX").string();
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  if (::mkdtemp(buf.data()) == nullptr) {
    return absl::InternalError(absl::StrCat(pattern, ": mkdtemp: ", std::strerror(errno)));
  }
  return std::string(buf.data());
}

// Owns what RunEmbedded starts and takes it down in the right order whatever path leaves the
// function: the worker first (it talks to the server), then the server (it holds the store's
// files open), then the directory.
class EmbeddedService {
 public:
  explicit EmbeddedService(std::string dir) : dir_(std::move(dir)) {}
  ~EmbeddedService() {
    stop_ = true;
    if (worker_.joinable()) worker_.join();
    if (server_) {
      server_->Shutdown();
      server_.reset();
    }
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  EmbeddedService(const EmbeddedService&) = delete;
  EmbeddedService& operator=(const EmbeddedService&) = delete;

  absl::Status Start(int threads) {
    server::CoordinatorOptions options;
    options.data_dir = dir_;
    options.listen_address = "";  // in-process only: nothing to configure, no port to clash
    absl::StatusOr<std::unique_ptr<server::CoordinatorServer>> server =
        server::CoordinatorServer::Start(options);
    if (!server.ok()) return server.status();
    server_ = std::move(*server);
    channel_ = server_->InProcessChannel();
    worker::WorkerOptions worker_options;
    worker_options.name = "embedded";
    worker_options.threads = threads;
    worker_ = std::thread([this, worker_options] {
      // RunWorker reports task failures to the coordinator itself; what it returns is only
      // whether it stopped cleanly, which a job's outcome already tells.
      worker::RunWorker(channel_, worker_options, stop_).IgnoreError();
    });
    return absl::OkStatus();
  }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }

 private:
  std::string dir_;
  std::unique_ptr<server::CoordinatorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::atomic<bool> stop_{false};
  std::thread worker_;
};

}  // namespace

absl::StatusOr<EmbeddedResult> RunEmbedded(const proto::Material& material,
                                           const proto::SamplingPlan& plan,
                                           const std::string& out_path, int threads,
                                           const JobCallback& progress) {
  absl::StatusOr<std::string> dir = MakeTempDir();
  if (!dir.ok()) return dir.status();
  EmbeddedService service(*dir);
  if (absl::Status s = service.Start(threads); !s.ok()) return s;

  std::unique_ptr<proto::JobService::Stub> jobs = proto::JobService::NewStub(service.channel());
  proto::SubmitRequest request;
  *request.mutable_material() = material;
  *request.mutable_plan() = plan;
  proto::SubmitResponse submitted;
  {
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    if (absl::Status s = FromGrpc(jobs->Submit(&context, request, &submitted), ""); !s.ok()) {
      return s;
    }
  }
  absl::StatusOr<proto::JobStatus> final_status = WatchJob(*jobs, submitted.job_id(), progress);
  if (!final_status.ok()) return final_status.status();
  if (final_status->state() != proto::SUCCEEDED) {
    return absl::AbortedError(absl::StrCat("job ", submitted.job_id(), " ",
                                           proto::JobState_Name(final_status->state()), ": ",
                                           final_status->error()));
  }
  std::unique_ptr<proto::BrdfService::Stub> brdf = proto::BrdfService::NewStub(service.channel());
  absl::StatusOr<DownloadResult> downloaded = DownloadDatabase(*brdf, submitted.job_id(), out_path);
  if (!downloaded.ok()) return downloaded.status();
  return EmbeddedResult{*final_status, downloaded->bytes, downloaded->sha256};
}

}  // namespace gonio::client
