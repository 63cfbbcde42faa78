// Shared pieces of the `gonio` Python module (issue 12): turning statuses into Python exceptions
// and the per-area binding functions that module.cpp calls.
#ifndef GONIO_CLIENT_PYTHON_BINDINGS_H_
#define GONIO_CLIENT_PYTHON_BINDINGS_H_

#include <pybind11/pybind11.h>

#include <string>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"

namespace gonio::python {

namespace py = pybind11;

// Raises the Python exception for a failed status (the GIL must be held): INVALID_ARGUMENT,
// OUT_OF_RANGE and FAILED_PRECONDITION are ValueError (bad input, as the CLI's exit code 2),
// NOT_FOUND is gonio.NotFoundError (a LookupError), anything else gonio.Error; the gonio
// exceptions carry .code (the status code's name, e.g. "NOT_FOUND") and .message.
[[noreturn]] void ThrowStatus(const absl::Status& status);

// Raises gonio.RpcError for a failed call to a coordinator, keeping the gRPC code and message.
[[noreturn]] void ThrowRpc(const grpc::Status& status);
// The same for a status that came through client/remote.cpp (FromGrpc keeps the code).
[[noreturn]] void ThrowRpc(const absl::Status& status);

void BindDatabase(py::module_& m);
void BindJobs(py::module_& m);
void BindColour(py::module_& m);
void BindTools(py::module_& m);

}  // namespace gonio::python

#endif  // GONIO_CLIENT_PYTHON_BINDINGS_H_
