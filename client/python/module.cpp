// The `gonio._gonio` extension module: the C++ half of `import gonio` (client/python/gonio holds
// the Python half, which re-exports these names).
#include <pybind11/pybind11.h>

#include "absl/strings/str_cat.h"
#include "bindings.h"
#include "spdlog/spdlog.h"

namespace gonio::python {
namespace {

[[noreturn]] void Raise(const char* class_name, const std::string& code,
                        const std::string& message) {
  py::object cls = py::module_::import("gonio.errors").attr(class_name);
  py::object exc = cls(code, message);
  PyErr_SetObject(cls.ptr(), exc.ptr());
  throw py::error_already_set();
}

std::string CodeName(absl::StatusCode code) { return absl::StatusCodeToString(code); }

}  // namespace

void ThrowStatus(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kFailedPrecondition:
      throw py::value_error(std::string(status.message()));
    case absl::StatusCode::kNotFound:
      Raise("NotFoundError", CodeName(status.code()), std::string(status.message()));
    default:
      Raise("Error", CodeName(status.code()), std::string(status.message()));
  }
}

void ThrowRpc(const grpc::Status& status) {
  // grpc::StatusCode and absl::StatusCode share their numbering (both are google.rpc.Code).
  Raise("RpcError", CodeName(static_cast<absl::StatusCode>(status.error_code())),
        status.error_message());
}

void ThrowRpc(const absl::Status& status) {
  Raise("RpcError", CodeName(status.code()), std::string(status.message()));
}

}  // namespace gonio::python

PYBIND11_MODULE(_gonio, m) {
  namespace py = pybind11;
  m.doc() = "gonio's C++ libraries: BRDF databases, materials, embedded and remote jobs, colour";
  m.attr("__version__") = GONIO_VERSION;
  // As the CLI does (commands.cpp): the embedded coordinator and worker log warnings only, to
  // stderr; gonio._gonio.set_log_level("info") shows their progress.
  spdlog::set_level(spdlog::level::warn);
  m.def(
      "set_log_level",
      [](const std::string& level) {
        const spdlog::level::level_enum l = spdlog::level::from_str(level);
        if (l == spdlog::level::off && level != "off") {
          throw py::value_error("level: one of trace, debug, info, warning, error, off");
        }
        spdlog::set_level(l);
      },
      py::arg("level"));
  gonio::python::BindDatabase(m);
  gonio::python::BindJobs(m);
  gonio::python::BindColour(m);
  gonio::python::BindTools(m);
}
