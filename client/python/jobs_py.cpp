// gonio.Material, gonio.run (the embedded mode of `gonio run`) and gonio.Client (the coordinator's
// JobService and BrdfService through client/remote.cpp, as `gonio submit/status/watch/cancel/
// download` use them).
#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/client_interceptor.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bindings.h"
#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "gonio/client/remote.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/service.grpc.pb.h"

namespace gonio::python {
namespace {

// The coordinator's default message limit, as client::MakeChannel sets it.
constexpr int kMaxMessageBytes = 64 << 20;

struct Material {
  proto::Material material;
};

Material FromStatusOr(absl::StatusOr<proto::Material> m) {
  if (!m.ok()) ThrowStatus(m.status());
  return Material{*std::move(m)};
}

// MATERIAL as run/submit take it: a gonio.Material, or a str naming a file or a preset (as the
// CLI's MATERIAL argument).
proto::Material MaterialArg(const py::handle& obj) {
  if (py::isinstance<Material>(obj)) return obj.cast<const Material&>().material;
  if (py::isinstance<py::str>(obj)) {
    return FromStatusOr(client::ResolveMaterial(obj.cast<std::string>())).material;
  }
  throw py::type_error("material: expected a gonio.Material or a file or preset name");
}

// A sampling plan from keyword arguments, None leaving a field to the coordinator's defaults; a
// plan that fails ValidatePlan raises ValueError naming the field, as BuildPlan does for flags.
proto::SamplingPlan PlanArg(const py::object& theta, const py::object& phi, const py::object& rays,
                            const py::object& wavelengths, const py::object& seed) {
  proto::SamplingPlan plan;
  auto doubles = [](const py::object& o) {
    if (py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o)) {
      return std::vector<double>{o.cast<double>()};
    }
    return o.cast<std::vector<double>>();
  };
  auto count = [](const char* field, const py::object& o) {
    const long long v = o.cast<long long>();
    if (v < 0) throw py::value_error(absl::StrCat(field, ": must not be negative, got ", v));
    return static_cast<uint64_t>(v);
  };
  if (!theta.is_none()) {
    for (double t : doubles(theta)) plan.add_theta_deg(t);
  }
  if (!phi.is_none()) {
    for (double p : doubles(phi)) plan.add_phi_deg(p);
  }
  if (!rays.is_none()) plan.set_rays(count("plan.rays", rays));
  if (!wavelengths.is_none()) {
    plan.set_wavelengths(static_cast<uint32_t>(
        std::min<uint64_t>(count("plan.wavelengths", wavelengths), UINT32_MAX)));
  }
  if (!seed.is_none()) plan.set_seed(count("plan.seed", seed));
  if (absl::Status s = proto::ValidatePlan(proto::WithDefaults(plan)); !s.ok()) ThrowStatus(s);
  return plan;
}

py::dict StatusDict(const proto::JobStatus& s) {
  py::dict d;
  d["job_id"] = s.job_id();
  d["state"] = proto::JobState_Name(s.state());
  d["material"] = s.material_name();
  d["tasks_total"] = s.tasks_total();
  d["tasks_done"] = s.tasks_done();
  d["tasks_running"] = s.tasks_running();
  d["error"] = s.error();
  d["created_unix_ms"] = s.created_unix_ms();
  d["updated_unix_ms"] = s.updated_unix_ms();
  d["database_bytes"] = s.database_bytes();
  d["eta_seconds"] = s.eta_seconds();
  d["owner"] = s.owner();
  d["priority"] = s.priority();
  return d;
}

// Adds `authorization: Bearer TOKEN` to every call's initial metadata (the coordinator's token
// convention, DESIGN.md "Security"). An interceptor rather than per-call metadata so that the
// calls client/remote.cpp makes itself (WatchJob, DownloadDatabase) carry it too, and rather than
// grpc::AccessTokenCredentials because call credentials are not sent on insecure channels.
class BearerInterceptor : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string& value) : value_(value) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({"authorization", value_});
    }
    methods->Proceed();
  }

 private:
  const std::string& value_;
};

class BearerFactory : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerFactory(std::string token) : value_("Bearer " + std::move(token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* info) override {
    return new BearerInterceptor(value_);
  }

 private:
  std::string value_;
};

std::shared_ptr<grpc::Channel> MakeClientChannel(const std::string& address,
                                                 const std::optional<std::string>& token,
                                                 const std::optional<std::string>& tls_ca) {
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (tls_ca) {
    std::ifstream in(*tls_ca, std::ios::binary);
    if (!in) {
      ThrowStatus(absl::NotFoundError(absl::StrCat(*tls_ca, ": cannot read the CA certificate")));
    }
    std::stringstream pem;
    pem << in.rdbuf();
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = pem.str();
    credentials = grpc::SslCredentials(options);
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  if (token) {
    if (token->empty()) throw py::value_error("token: must not be empty");
    interceptors.push_back(std::make_unique<BearerFactory>(*token));
  }
  return grpc::experimental::CreateCustomChannelWithInterceptors(address, credentials, args,
                                                                 std::move(interceptors));
}

// Client.watch(job): the job's status updates (JobService.Watch) as a Python iterator that ends
// after the update with a final state. Dropping it early cancels the stream.
class WatchStream {
 public:
  WatchStream(std::shared_ptr<proto::JobService::Stub> jobs, const std::string& job_id)
      : jobs_(std::move(jobs)), context_(std::make_unique<grpc::ClientContext>()) {
    proto::WatchJobRequest request;
    request.set_job_id(job_id);
    reader_ = jobs_->Watch(context_.get(), request);
  }
  ~WatchStream() {
    if (!finished_) {
      context_->TryCancel();
      py::gil_scoped_release release;
      proto::JobStatus ignored;
      while (reader_->Read(&ignored)) {
      }
      reader_->Finish().error_code();
    }
  }
  WatchStream(const WatchStream&) = delete;
  WatchStream& operator=(const WatchStream&) = delete;

  py::dict Next() {
    if (finished_ || final_seen_) Finish();
    proto::JobStatus status;
    bool got = false;
    {
      py::gil_scoped_release release;
      got = reader_->Read(&status);
    }
    if (!got) Finish();
    if (client::IsFinal(status.state())) final_seen_ = true;
    return StatusDict(status);
  }

 private:
  [[noreturn]] void Finish() {
    if (!finished_) {
      finished_ = true;
      if (final_seen_) context_->TryCancel();
      grpc::Status s;
      {
        py::gil_scoped_release release;
        proto::JobStatus ignored;
        while (reader_->Read(&ignored)) {
        }
        s = reader_->Finish();
      }
      if (!s.ok() && !(final_seen_ && s.error_code() == grpc::StatusCode::CANCELLED)) ThrowRpc(s);
    }
    throw py::stop_iteration();
  }

  std::shared_ptr<proto::JobService::Stub> jobs_;
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReader<proto::JobStatus>> reader_;
  bool final_seen_ = false, finished_ = false;
};

class Client {
 public:
  Client(const std::string& address, std::optional<std::string> token,
         std::optional<std::string> tls_ca)
      : address_(address),
        channel_(MakeClientChannel(address, token, tls_ca)),
        jobs_(proto::JobService::NewStub(channel_)),
        brdf_(proto::BrdfService::NewStub(channel_)) {}

  const std::string& address() const { return address_; }

  std::string Submit(const py::handle& material, const py::object& theta, const py::object& phi,
                     const py::object& rays, const py::object& wavelengths,
                     const py::object& seed) {
    proto::SubmitRequest request;
    *request.mutable_material() = MaterialArg(material);
    *request.mutable_plan() = PlanArg(theta, phi, rays, wavelengths, seed);
    proto::SubmitResponse response;
    Unary([&](grpc::ClientContext* c) { return jobs_->Submit(c, request, &response); });
    return response.job_id();
  }

  py::dict Status(const std::string& job_id) {
    proto::GetJobRequest request;
    request.set_job_id(job_id);
    proto::JobStatus response;
    Unary([&](grpc::ClientContext* c) { return jobs_->Get(c, request, &response); });
    return StatusDict(response);
  }

  // Every job the caller may see, page after page (issue 27: List is paged).
  py::list List() {
    proto::ListJobsRequest request;
    py::list out;
    for (;;) {
      proto::ListJobsResponse response;
      Unary([&](grpc::ClientContext* c) { return jobs_->List(c, request, &response); });
      for (const proto::JobStatus& s : response.jobs()) out.append(StatusDict(s));
      if (response.next_page_token().empty()) break;
      request.set_page_token(response.next_page_token());
    }
    return out;
  }

  void Delete(const std::string& job_id) {
    proto::DeleteJobRequest request;
    request.set_job_id(job_id);
    proto::DeleteJobResponse response;
    Unary([&](grpc::ClientContext* c) { return jobs_->Delete(c, request, &response); });
  }

  py::dict Cancel(const std::string& job_id) {
    proto::CancelJobRequest request;
    request.set_job_id(job_id);
    proto::JobStatus response;
    Unary([&](grpc::ClientContext* c) { return jobs_->Cancel(c, request, &response); });
    return StatusDict(response);
  }

  std::unique_ptr<WatchStream> Watch(const std::string& job_id) {
    return std::make_unique<WatchStream>(jobs_, job_id);
  }

  // client::DownloadDatabase: chunks checked against the announced size and SHA-256, the file
  // renamed into place only when whole.
  py::dict Download(const std::string& job_id, const std::string& path) {
    absl::StatusOr<client::DownloadResult> r;
    {
      py::gil_scoped_release release;
      r = client::DownloadDatabase(*brdf_, job_id, path);
    }
    if (!r.ok()) ThrowRpc(r.status());
    py::dict d;
    d["path"] = path;
    d["bytes"] = r->bytes;
    d["sha256"] = r->sha256;
    return d;
  }

 private:
  template <typename Call>
  void Unary(const Call& call) {
    grpc::Status s;
    {
      py::gil_scoped_release release;
      grpc::ClientContext context;
      client::SetDeadline(context, client::kCallSeconds);
      s = call(&context);
    }
    if (!s.ok()) ThrowRpc(s);
  }

  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::shared_ptr<proto::JobService::Stub> jobs_;
  std::unique_ptr<proto::BrdfService::Stub> brdf_;
};

// gonio.run: client::RunEmbedded with the GIL released; `progress` (a callable or None) gets
// each status dict on this thread.
py::dict Run(const py::handle& material, const std::string& out, const py::object& theta,
             const py::object& phi, const py::object& rays, const py::object& wavelengths,
             const py::object& seed, int threads, const py::object& progress) {
  const proto::Material m = MaterialArg(material);
  const proto::SamplingPlan plan = PlanArg(theta, phi, rays, wavelengths, seed);
  if (threads < 0) throw py::value_error("threads: must not be negative (0: all cores)");
  client::JobCallback callback;
  std::optional<py::error_already_set> callback_error;
  if (!progress.is_none()) {
    callback = [&](const proto::JobStatus& s) {
      py::gil_scoped_acquire acquire;
      if (callback_error) return;
      try {
        progress(StatusDict(s));
      } catch (py::error_already_set& e) {
        callback_error = std::move(e);
      }
    };
  }
  absl::StatusOr<client::EmbeddedResult> result;
  {
    py::gil_scoped_release release;
    result = client::RunEmbedded(m, plan, out, threads, callback);
  }
  if (callback_error) throw std::move(*callback_error);
  if (!result.ok()) ThrowStatus(result.status());
  py::dict d = StatusDict(result->status);
  d["path"] = out;
  d["bytes"] = result->bytes;
  d["sha256"] = result->sha256;
  return d;
}

}  // namespace

void BindJobs(py::module_& m) {
  py::class_<Material>(m, "Material", R"(A material description (proto/gonio/material.proto),
parsed and validated as the CLI does: errors raise ValueError naming the line or the field.)")
      .def_static(
          "from_text",
          [](const std::string& text, const std::string& source) {
            return FromStatusOr(proto::ParseMaterialText(text, source));
          },
          py::arg("text"), py::arg("source") = "<text>",
          "parse protobuf text format; errors read 'SOURCE:LINE:COLUMN: ...' or "
          "'SOURCE: field: ...'")
      .def_static(
          "from_file",
          [](const std::string& path) { return FromStatusOr(proto::LoadMaterialFile(path)); },
          py::arg("path"))
      .def_static(
          "preset", [](const std::string& name) { return FromStatusOr(client::LoadPreset(name)); },
          py::arg("name"), "a shipped preset (gonio.presets() lists them)")
      .def_static(
          "from_bytes",
          [](const py::bytes& data) {
            proto::Material material;
            if (!material.ParseFromString(std::string(data))) {
              throw py::value_error("not a serialized gonio.proto.Material");
            }
            if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) ThrowStatus(s);
            return Material{std::move(material)};
          },
          py::arg("data"))
      .def("to_text", [](const Material& m) { return proto::MaterialToText(m.material); })
      .def("to_bytes", [](const Material& m) { return py::bytes(m.material.SerializeAsString()); })
      .def_property_readonly("name", [](const Material& m) { return m.material.name(); })
      .def_property_readonly("description",
                             [](const Material& m) { return m.material.description(); })
      .def("__repr__", [](const Material& m) {
        return absl::StrCat("<gonio.Material '", m.material.name(), "'>");
      });

  m.def("presets", &client::ListPresets, "names of the shipped material presets");
  m.def("preset_text", [](const std::string& name) {
    absl::StatusOr<std::string> t = client::PresetText(name);
    if (!t.ok()) ThrowStatus(t.status());
    return *t;
  });

  m.def("_run", &Run, py::arg("material"), py::arg("out"), py::arg("theta") = py::none(),
        py::arg("phi") = py::none(), py::arg("rays") = py::none(),
        py::arg("wavelengths") = py::none(), py::arg("seed") = py::none(), py::arg("threads") = 0,
        py::arg("progress") = py::none());

  py::class_<WatchStream>(m, "WatchStream")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__", &WatchStream::Next);

  py::class_<Client>(m, "Client", R"(A coordinator's job and BRDF services.

token: sent with every call as metadata 'authorization: Bearer TOKEN'. tls_ca: path of the PEM
root certificates that the coordinator's TLS certificate must chain to (TLS is used only when
it is given). Failed calls raise gonio.RpcError with the gRPC code (e.g. 'NOT_FOUND') and
message.)")
      .def(py::init<const std::string&, std::optional<std::string>, std::optional<std::string>>(),
           py::arg("address"), py::arg("token") = py::none(), py::arg("tls_ca") = py::none())
      .def_property_readonly("address", &Client::address)
      .def("submit", &Client::Submit, py::arg("material"), py::arg("theta") = py::none(),
           py::arg("phi") = py::none(), py::arg("rays") = py::none(),
           py::arg("wavelengths") = py::none(), py::arg("seed") = py::none(),
           "submit a job; returns its id")
      .def("status", &Client::Status, py::arg("job"))
      .def("list", &Client::List)
      .def("cancel", &Client::Cancel, py::arg("job"))
      .def("delete", &Client::Delete, py::arg("job"),
           "removes a finished job and its database (its owner or an admin)")
      .def("watch", &Client::Watch, py::arg("job"),
           "an iterator of status dicts, ending after the one with a final state")
      .def("download", &Client::Download, py::arg("job"), py::arg("path"),
           "stream the job's BRDF database into path, checksum verified");
}

}  // namespace gonio::python
