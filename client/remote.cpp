#include "gonio/client/remote.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "gonio/storage/database.h"
#include "spdlog/spdlog.h"

namespace gonio::client {
namespace {

// The coordinator's default limit (server::CoordinatorOptions::max_message_bytes).
constexpr int kMaxMessageBytes = 64 << 20;

// A file descriptor that closes itself; the temporary download file is removed unless kept.
class TempFile {
 public:
  explicit TempFile(std::string path) : path_(std::move(path)) {
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  }
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!kept_) std::remove(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  bool ok() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  absl::Status Write(const std::string& data) {
    size_t done = 0;
    while (done < data.size()) {
      const ssize_t n = ::write(fd_, data.data() + done, data.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return Errno("write");
      done += static_cast<size_t>(n);
    }
    return absl::OkStatus();
  }
  // Syncs and closes; the data is on disk before the rename makes it visible.
  absl::Status Close() {
    if (::fsync(fd_) != 0) return Errno("fsync");
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) return Errno("close");
    return absl::OkStatus();
  }
  absl::Status RenameTo(const std::string& target) {
    if (std::rename(path_.c_str(), target.c_str()) != 0) return Errno("rename");
    kept_ = true;
    return absl::OkStatus();
  }

 private:
  absl::Status Errno(const char* what) const {
    return absl::InternalError(absl::StrCat(path_, ": ", what, ": ", std::strerror(errno)));
  }
  std::string path_;
  int fd_ = -1;
  bool kept_ = false;
};

}  // namespace

std::string DefaultCoordinator() {
  const char* env = std::getenv("GONIO_COORDINATOR");
  if (env != nullptr && *env != '\0') return env;
  return "localhost:50051";
}

namespace {
std::mutex security_mu;
proto::ChannelSecurity security;  // guarded by security_mu
}  // namespace

void SetChannelSecurity(const proto::ChannelSecurity& s) {
  std::lock_guard lock(security_mu);
  security = s;
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeCheckedChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  proto::ChannelSecurity s;
  {
    std::lock_guard lock(security_mu);
    s = security;
  }
  return proto::MakeCoordinatorChannel(address, s, args);
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address) {
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeCheckedChannel(address);
  if (channel.ok()) return *std::move(channel);
  // The CLI checks with MakeCheckedChannel before a command runs; a caller that did not gets a
  // channel without TLS or token, which a secured coordinator refuses with its own message.
  spdlog::error("{}", std::string(channel.status().message()));
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  // Reconnect within a second of a restarted coordinator: gRPC's default backoff grows to two
  // minutes, past WatchJob's reconnect window (issue 13, B8).
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

absl::Status FromGrpc(const grpc::Status& status, const std::string& context) {
  if (status.ok()) return absl::OkStatus();
  // grpc::StatusCode and absl::StatusCode share their numbering (both are google.rpc.Code).
  const auto code = static_cast<absl::StatusCode>(status.error_code());
  std::string message = status.error_message();
  if (status.error_code() == grpc::StatusCode::UNAVAILABLE) {
    message = absl::StrCat("coordinator unavailable: ", message);
  }
  return absl::Status(code, context.empty() ? message : absl::StrCat(context, ": ", message));
}

void SetDeadline(grpc::ClientContext& context, double seconds) {
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
}

bool IsFinal(proto::JobState state) {
  return state == proto::SUCCEEDED || state == proto::FAILED || state == proto::CANCELLED;
}

absl::StatusOr<proto::JobStatus> WatchJob(proto::JobService::StubInterface& jobs,
                                          const std::string& job_id, const JobCallback& on_update,
                                          double reconnect_seconds) {
  using Clock = std::chrono::steady_clock;
  bool heard = false;
  Clock::time_point give_up = Clock::time_point::max();
  for (;;) {
    grpc::ClientContext context;
    if (give_up != Clock::time_point::max()) {
      // Reconnecting: wait for the coordinator for the rest of the window rather than failing
      // fast while the channel is down, so the whole window counts (issue 13, B8).
      context.set_wait_for_ready(true);
      context.set_deadline(
          std::chrono::system_clock::now() +
          std::chrono::duration_cast<std::chrono::system_clock::duration>(give_up - Clock::now()));
    }
    proto::WatchJobRequest request;
    request.set_job_id(job_id);
    std::unique_ptr<grpc::ClientReaderInterface<proto::JobStatus>> reader =
        jobs.Watch(&context, request);
    proto::JobStatus status;
    while (reader->Read(&status)) {
      heard = true;
      give_up = Clock::time_point::max();
      if (on_update) on_update(status);
      if (IsFinal(status.state())) {
        context.TryCancel();  // the server ends the stream here anyway; don't wait for it
        reader->Finish();
        return status;
      }
    }
    const grpc::Status end = reader->Finish();
    const bool waited_out = give_up != Clock::time_point::max() &&
                            end.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
    if (!end.ok() && end.error_code() != grpc::StatusCode::UNAVAILABLE && !waited_out) {
      return FromGrpc(end, absl::StrCat("watch ", job_id));
    }
    // Never reached it: fail now instead of retrying a wrong address for half a minute.
    if (!heard && !end.ok()) return FromGrpc(end, absl::StrCat("watch ", job_id));
    // The stream ended before the job did: the coordinator went away. Its job store resumes
    // the job when it comes back, so keep trying for a while.
    if (give_up == Clock::time_point::max()) {
      give_up = Clock::now() + std::chrono::milliseconds(int64_t(reconnect_seconds * 1000));
    }
    if (Clock::now() >= give_up) {
      return absl::UnavailableError(
          absl::StrCat("watch ", job_id, ": lost the coordinator: ", end.error_message()));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

absl::StatusOr<DownloadResult> DownloadDatabase(proto::BrdfService::StubInterface& brdf,
                                                const std::string& job_id,
                                                const std::string& out_path) {
  // Beside the target, so the final rename stays on one file system and is atomic.
  TempFile file(absl::StrCat(out_path, ".part-", ::getpid()));
  if (!file.ok()) {
    return absl::PermissionDeniedError(
        absl::StrCat(file.path(), ": cannot create: ", std::strerror(errno)));
  }
  grpc::ClientContext context;
  SetDeadline(context, 3600.0);  // a stalled stream must not hang the client forever
  proto::DownloadRequest request;
  request.set_job_id(job_id);
  std::unique_ptr<grpc::ClientReaderInterface<proto::DownloadChunk>> reader =
      brdf.Download(&context, request);
  proto::DownloadChunk chunk;
  uint64_t received = 0, total = 0;
  std::string sha256;
  bool first = true;
  absl::Status failure;
  while (failure.ok() && reader->Read(&chunk)) {
    if (first) {
      total = chunk.total_bytes();
      sha256 = chunk.sha256();
      first = false;
    }
    if (chunk.offset() != received || chunk.total_bytes() != total || chunk.sha256() != sha256 ||
        received + chunk.data().size() > total) {
      failure = absl::DataLossError(
          absl::StrCat("download ", job_id, ": inconsistent chunk at offset ", chunk.offset(),
                       " (expected ", received, " of ", total, " bytes)"));
      break;
    }
    failure = file.Write(chunk.data());
    received += chunk.data().size();
  }
  if (!failure.ok()) {
    context.TryCancel();
    reader->Finish();
    return failure;
  }
  if (absl::Status s = FromGrpc(reader->Finish(), absl::StrCat("download ", job_id)); !s.ok()) {
    return s;
  }
  if (first) return absl::DataLossError(absl::StrCat("download ", job_id, ": no data"));
  if (received != total) {
    return absl::DataLossError(
        absl::StrCat("download ", job_id, ": got ", received, " of ", total, " bytes"));
  }
  if (absl::Status s = file.Close(); !s.ok()) return s;
  absl::StatusOr<std::string> actual = storage::FileSha256(file.path());
  if (!actual.ok()) return actual.status();
  if (!absl::EqualsIgnoreCase(*actual, sha256)) {
    return absl::DataLossError(absl::StrCat("download ", job_id, ": checksum mismatch: sha256 ",
                                            *actual, ", the server sent ", sha256));
  }
  if (absl::Status s = file.RenameTo(out_path); !s.ok()) return s;
  return DownloadResult{received, sha256};
}

}  // namespace gonio::client
