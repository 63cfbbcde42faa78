// Talking to a coordinator: channels, status conversion, following a job, downloading its BRDF
// database. Shared by the CLI's remote commands and by the embedded mode, so both take one path.
#ifndef GONIO_CLIENT_REMOTE_H_
#define GONIO_CLIENT_REMOTE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/proto/channel.h"
#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"

namespace gonio::client {

// The address the CLI talks to when --coordinator is not given: $GONIO_COORDINATOR when set and
// non-empty, else "localhost:50051".
std::string DefaultCoordinator();

// A channel to `address` ("host:port") whose message limits match the coordinator's, with the
// TLS and token of SetChannelSecurity (default: plaintext, a token from $GONIO_TOKEN). When that
// security cannot be set up (an unreadable file, a token to a non-loopback plaintext address) the
// error is logged and the channel is plaintext without a token; MakeCheckedChannel returns it.
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address);
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeCheckedChannel(const std::string& address);

// The TLS files and token source every later MakeChannel uses (the CLI's --tls* and
// --token-file flags). Thread-safe.
void SetChannelSecurity(const proto::ChannelSecurity& security);

// The same code with `context` (when non-empty) and the server's message: "context: message".
// UNAVAILABLE says that the coordinator could not be reached.
absl::Status FromGrpc(const grpc::Status& status, const std::string& context);

// Deadline for unary calls to the coordinator.
inline constexpr double kCallSeconds = 30.0;
void SetDeadline(grpc::ClientContext& context, double seconds);

// SUCCEEDED, FAILED or CANCELLED.
bool IsFinal(proto::JobState state);

using JobCallback = std::function<void(const proto::JobStatus&)>;

// Follows a job with JobService.Watch until it reaches a final state, calling `on_update` (may be
// empty) with every status received, on the calling thread. When the stream drops after it
// delivered something (the coordinator restarted; its store resumes the job), reconnects for up
// to `reconnect_seconds`. Returns the final status whatever its state; an error only when the job
// cannot be followed (NOT_FOUND, UNAVAILABLE, ...).
absl::StatusOr<proto::JobStatus> WatchJob(proto::JobService::StubInterface& jobs,
                                          const std::string& job_id, const JobCallback& on_update,
                                          double reconnect_seconds = 30.0);

struct DownloadResult {
  uint64_t bytes = 0;
  std::string sha256;  // lowercase hex, verified
};

// Streams a finished job's database (BrdfService.Download) into `out_path`. The chunks are written
// to a temporary file beside it, checked (contiguous offsets, the announced size, the SHA-256 the
// server sends with every chunk), synced and renamed over `out_path`; on any error the temporary
// file is removed and `out_path` is left as it was. DATA_LOSS when the checksum or size differ.
absl::StatusOr<DownloadResult> DownloadDatabase(proto::BrdfService::StubInterface& brdf,
                                                const std::string& job_id,
                                                const std::string& out_path);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_REMOTE_H_
