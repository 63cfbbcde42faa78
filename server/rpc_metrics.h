// Counts and times every gRPC call the coordinator handles (gonio_rpc_seconds{method,code}, see
// server/metrics.h), in one place: a server interceptor, which sees every method and the status
// it ends with. Calls the token check refuses before dispatch (UNAUTHENTICATED,
// PERMISSION_DENIED) never reach a handler and are not counted. Private to gonio_server.
#ifndef GONIO_SERVER_RPC_METRICS_H_
#define GONIO_SERVER_RPC_METRICS_H_

#include <memory>

#include "grpcpp/support/server_interceptor.h"
#include "metrics.h"

namespace gonio::server {

// For grpc::ServerBuilder::experimental().SetInterceptorCreators. `metrics` must outlive the
// server.
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeRpcMetricsInterceptor(
    Metrics* metrics);

}  // namespace gonio::server

#endif  // GONIO_SERVER_RPC_METRICS_H_
