#include "gonio/client/commands.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "delete_command.h"
#include "design_command.h"
#include "export_command.h"
#include "fit_command.h"
#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "gonio/client/remote.h"
#include "gonio/client/theta_auto.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/capture_error.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/worker/coherence.h"
#include "google/protobuf/util/json_util.h"
#include "index_command.h"
#include "json_output.h"
#include "json_writer.h"
#include "logs_command.h"
#include "measure_command.h"
#include "plot_command.h"
#include "priority_command.h"
#include "progress.h"
#include "render_command.h"
#include "sampling_flags.h"
#include "section_command.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "sweep_command.h"
#include "terminal_text.h"

namespace gonio::client {
namespace {

using internal::JsonNumbers;
using internal::JsonObject;
using internal::SamplingFlags;

// ---------------------------------------------------------------------------------------------
// Output

// Proto messages (job status, job and worker lists) are printed with protobuf's own JSON mapping,
// field names as in service.proto, so `--json` shows what grpcurl would show for the same call.
// Spectra go through json_writer.h instead (see there why).
absl::StatusOr<std::string> ProtoJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(message, &out, options);
  if (!status.ok()) return absl::InternalError(status.ToString());
  return out;
}

absl::Status PrintProtoJson(const google::protobuf::Message& message) {
  absl::StatusOr<std::string> json = ProtoJson(message);
  if (!json.ok()) return json.status();
  std::printf("%s\n", json->c_str());
  return absl::OkStatus();
}

std::string Age(int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  return absl::StrCat(std::max<int64_t>(0, (now_ms - unix_ms) / 1000), "s ago");
}

void PrintStatus(const proto::JobStatus& s) {
  std::printf("job       %s\n", internal::TerminalSafe(s.job_id()).c_str());
  std::printf("state     %s\n", proto::JobState_Name(s.state()).c_str());
  std::printf("material  %s\n", internal::TerminalSafe(s.material_name()).c_str());
  std::printf("priority  %d\n", s.priority());
  if (!s.sweep_id().empty()) {
    std::printf("sweep     %s\n", internal::TerminalSafe(s.sweep_id()).c_str());
  }
  std::printf("tasks     %u/%u done, %u running\n", s.tasks_done(), s.tasks_total(),
              s.tasks_running());
  if (s.state() == proto::RUNNING && s.eta_seconds() >= 0) {
    std::printf("eta       %.0f s\n", s.eta_seconds());
  }
  if (s.database_bytes() > 0) {
    std::printf("database  %llu bytes\n", static_cast<unsigned long long>(s.database_bytes()));
  }
  if (!s.error().empty()) std::printf("error     %s\n", internal::TerminalSafe(s.error()).c_str());
  std::printf("updated   %s\n", Age(s.updated_unix_ms()).c_str());
}

void PrintSpectrumTable(const std::vector<double>& nm, const std::vector<double>& a,
                        const std::vector<double>& b, const char* a_name, const char* b_name) {
  std::printf("%10s  %14s", "lambda_nm", a_name);
  if (b_name) std::printf("  %14s", b_name);
  std::printf("\n");
  for (size_t i = 0; i < nm.size(); ++i) {
    std::printf("%10.1f  %14.6f", nm[i], i < a.size() ? a[i] : 0.0);
    if (b_name) std::printf("  %14.6f", i < b.size() ? b[i] : 0.0);
    std::printf("\n");
  }
}

// A file name from a material name: what the shell and other tools take without quoting.
std::string DefaultDatabasePath(const proto::Material& material, const std::string& arg) {
  std::string name = material.name();
  if (name.empty()) name = std::filesystem::path(arg).stem().string();
  if (name.empty()) name = "material";
  for (char& c : name) {
    if (!(absl::ascii_isalnum(c) || c == '.' || c == '-' || c == '_')) c = '_';
  }
  return name + ".db";
}

// ---------------------------------------------------------------------------------------------
// Commands

struct Options {
  // shared
  std::string coordinator = DefaultCoordinator();
  bool json = false;
  // run, submit
  std::string material;
  // One set per command: each holds the CLI11 options that tell whether a flag was given.
  SamplingFlags run_sampling, submit_sampling;
  std::string priority;  // submit; parsed there, so "-5" is a value
  std::string out;
  int threads = 0;
  bool quiet = false;
  // status, watch, cancel, download
  std::string job;
  // watch: how long to wait for a coordinator that went away (issue 27: a fixed 30 s gave up
  // during a longer restart)
  double reconnect_for = 600;
  // list: one page (issue 27)
  uint32_t list_limit = 0;
  std::string page_token;
  // info, albedo, eval
  std::string db;
  double theta = 0, phi = 0;
  std::string in_dir, out_dir;
  bool mueller = false;  // eval --mueller (issue 32)
  // plot
  internal::PlotFlags plot;
};

// A unary call's outcome. An unreachable coordinator is named by its address; any other error
// keeps the server's message (which starts with the field for INVALID_ARGUMENT) after `what`.
absl::Status RpcStatus(const grpc::Status& s, const Options& o, const std::string& what) {
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return absl::UnavailableError(
        absl::StrCat("coordinator at ", o.coordinator, " unavailable: ", s.error_message()));
  }
  return FromGrpc(s, what);
}

absl::Status CmdRun(const Options& o) {
  absl::StatusOr<proto::Material> material = ResolveMaterial(o.material);
  if (!material.ok()) return material.status();
  absl::StatusOr<proto::SamplingPlan> plan = internal::BuildPlan(o.run_sampling);
  if (!plan.ok()) return plan.status();
  const std::string out = o.out.empty() ? DefaultDatabasePath(*material, o.material) : o.out;

  uint64_t bytes = 0;
  if (plan->has_theta_auto()) {
    // Issue 31 item 3: passes of ordinary embedded runs, each into a file beside OUT, merged.
    const std::string pass_path = out + ".pass";
    absl::StatusOr<storage::BrdfDatabase> merged = RunThetaAuto(
        *plan,
        [&](const proto::SamplingPlan& pass_plan, int) -> absl::StatusOr<storage::BrdfDatabase> {
          internal::ProgressBar bar(stderr);
          absl::StatusOr<EmbeddedResult> result = RunEmbedded(
              *material, pass_plan, pass_path, o.threads, [&](const proto::JobStatus& s) {
                if (!o.quiet) bar.Update(s);
              });
          bar.Finish();
          if (!result.ok()) return result.status();
          absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(pass_path);
          std::error_code ec;
          std::filesystem::remove(pass_path, ec);
          return db;
        },
        [&](const std::string& line) {
          if (!o.quiet) std::fprintf(stderr, "theta auto %s\n", line.c_str());
        });
    if (!merged.ok()) return merged.status();
    if (absl::Status s = storage::WriteBrdfDatabase(out, *merged); !s.ok()) return s;
    std::error_code ec;
    bytes = std::filesystem::file_size(out, ec);
  } else {
    internal::ProgressBar bar(stderr);
    absl::StatusOr<EmbeddedResult> result =
        RunEmbedded(*material, *plan, out, o.threads, [&](const proto::JobStatus& s) {
          if (!o.quiet) bar.Update(s);
        });
    bar.Finish();
    if (!result.ok()) return result.status();
    bytes = result->bytes;
  }

  // The spectrum a person wants first: normal incidence when sampled, else the first direction.
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(out);
  if (!db.ok()) return db.status();
  if (db->sphere.incident_size() == 0) return absl::InternalError(out + ": no incident directions");
  const proto::IncidentSample* sample = &db->sphere.incident(0);
  if (absl::StatusOr<int> i = storage::FindIncident(db->sphere, 0, 0); i.ok()) {
    sample = &db->sphere.incident(*i);
  }
  absl::StatusOr<storage::Albedo> albedo = storage::ComputeAlbedo(
      db->sphere, sample->incident().theta_deg(), sample->incident().phi_deg());
  if (!albedo.ok()) return albedo.status();
  std::printf("%s: reflectance at theta %g, phi %g degrees (%llu rays)\n",
              db->material.name().c_str(), sample->incident().theta_deg(),
              sample->incident().phi_deg(), static_cast<unsigned long long>(sample->rays()));
  PrintSpectrumTable(albedo->wavelength_nm, albedo->reflectance, albedo->transmittance,
                     "reflectance", "transmittance");
  std::printf("wrote %s (%llu bytes)\n", out.c_str(), static_cast<unsigned long long>(bytes));
  return absl::OkStatus();
}

absl::Status CmdSubmit(const Options& o) {
  absl::StatusOr<proto::Material> material = ResolveMaterial(o.material);
  if (!material.ok()) return material.status();
  absl::StatusOr<proto::SamplingPlan> plan = internal::BuildPlan(o.submit_sampling);
  if (!plan.ok()) return plan.status();
  if (plan->has_theta_auto()) {
    return absl::UnimplementedError(
        "--theta auto: gonio submit cannot choose angles on a coordinator yet (gonio run can)");
  }
  int priority = 0;
  if (!o.priority.empty()) {
    absl::StatusOr<int> p = internal::ParsePriority("--priority", o.priority);
    if (!p.ok()) return p.status();
    priority = *p;
  }
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  proto::SubmitRequest request;
  *request.mutable_material() = *material;
  *request.mutable_plan() = *plan;
  request.set_priority(priority);
  proto::SubmitResponse response;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcStatus(jobs->Submit(&context, request, &response), o, ""); !s.ok()) {
    return s;
  }
  if (o.json) {
    std::printf("%s\n", JsonObject().String("job_id", response.job_id()).str().c_str());
  } else {
    std::printf("%s\n", response.job_id().c_str());
  }
  return absl::OkStatus();
}

absl::StatusOr<proto::JobStatus> GetJob(const Options& o) {
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  proto::GetJobRequest request;
  request.set_job_id(o.job);
  proto::JobStatus status;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcStatus(jobs->Get(&context, request, &status), o, "job " + o.job);
      !s.ok()) {
    return s;
  }
  return status;
}

absl::Status CmdStatus(const Options& o) {
  absl::StatusOr<proto::JobStatus> status = GetJob(o);
  if (!status.ok()) return status.status();
  if (o.json) return PrintProtoJson(*status);
  PrintStatus(*status);
  return absl::OkStatus();
}

absl::Status CmdList(const Options& o) {
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  // One page with --limit or --page-token (its next_page_token printed); else every page.
  const bool one_page = o.list_limit > 0 || !o.page_token.empty();
  proto::ListJobsRequest request;
  request.set_limit(o.list_limit);
  request.set_page_token(o.page_token);
  proto::ListJobsResponse response;
  for (;;) {
    proto::ListJobsResponse page;
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    if (absl::Status s = RpcStatus(jobs->List(&context, request, &page), o, "list"); !s.ok()) {
      return s;
    }
    for (proto::JobStatus& j : *page.mutable_jobs()) *response.add_jobs() = std::move(j);
    response.set_next_page_token(page.next_page_token());
    if (one_page || page.next_page_token().empty()) break;
    request.set_page_token(page.next_page_token());
  }
  if (o.json) return PrintProtoJson(response);
  if (!response.next_page_token().empty()) {
    std::fprintf(stderr, "more: gonio list --page-token %s\n", response.next_page_token().c_str());
  }
  std::printf("%-36s  %-9s  %9s  %-24s  %s\n", "JOB", "STATE", "TASKS", "MATERIAL", "ERROR");
  for (const proto::JobStatus& j : response.jobs()) {
    std::printf("%-36s  %-9s  %9s  %-24s  %s\n", internal::TerminalSafe(j.job_id()).c_str(),
                proto::JobState_Name(j.state()).c_str(),
                absl::StrCat(j.tasks_done(), "/", j.tasks_total()).c_str(),
                internal::TerminalSafe(j.material_name()).c_str(),
                internal::TerminalSafe(j.error()).c_str());
  }
  return absl::OkStatus();
}

absl::Status CmdWorkers(const Options& o) {
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  proto::ListWorkersResponse response;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcStatus(
          jobs->ListWorkers(&context, proto::ListWorkersRequest(), &response), o, "workers");
      !s.ok()) {
    return s;
  }
  if (o.json) return PrintProtoJson(response);
  std::printf("%-36s  %-20s  %7s  %-5s  %-40s  %6s  %s\n", "WORKER", "NAME", "THREADS", "BUSY",
              "TASK", "DONE", "SEEN");
  for (const proto::WorkerInfo& w : response.workers()) {
    const std::string task =
        w.busy() ? absl::StrCat(w.current_job_id(), "/", w.current_task_index()) : "-";
    std::printf("%-36s  %-20s  %7u  %-5s  %-40s  %6llu  %s\n", w.worker_id().c_str(),
                internal::TerminalSafe(w.name()).c_str(), w.threads(), w.busy() ? "yes" : "no",
                task.c_str(), static_cast<unsigned long long>(w.tasks_completed()),
                Age(w.last_seen_unix_ms()).c_str());
  }
  return absl::OkStatus();
}

absl::Status CmdWatch(const Options& o) {
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  internal::ProgressBar bar(stderr);
  absl::StatusOr<proto::JobStatus> status = WatchJob(
      *jobs, o.job, [&](const proto::JobStatus& s) { bar.Update(s); }, o.reconnect_for);
  bar.Finish();
  if (!status.ok()) return status.status();
  if (status->state() != proto::SUCCEEDED) {
    return absl::AbortedError(absl::StrCat("job ", o.job, " ",
                                           proto::JobState_Name(status->state()),
                                           status->error().empty() ? "" : ": ", status->error()));
  }
  std::printf("job %s SUCCEEDED: %u/%u tasks, %llu bytes\n", o.job.c_str(), status->tasks_done(),
              status->tasks_total(), static_cast<unsigned long long>(status->database_bytes()));
  return absl::OkStatus();
}

absl::Status CmdCancel(const Options& o) {
  auto jobs = proto::JobService::NewStub(MakeChannel(o.coordinator));
  proto::CancelJobRequest request;
  request.set_job_id(o.job);
  proto::JobStatus status;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = RpcStatus(jobs->Cancel(&context, request, &status), o, "cancel " + o.job);
      !s.ok()) {
    return s;
  }
  if (o.json) return PrintProtoJson(status);
  std::printf("job %s %s\n", status.job_id().c_str(), proto::JobState_Name(status.state()).c_str());
  return absl::OkStatus();
}

absl::Status CmdDownload(const Options& o) {
  const std::string out = o.out.empty() ? o.job + ".db" : o.out;
  auto brdf = proto::BrdfService::NewStub(MakeChannel(o.coordinator));
  absl::StatusOr<DownloadResult> result = DownloadDatabase(*brdf, o.job, out);
  if (!result.ok()) return result.status();
  std::printf("wrote %s (%llu bytes, sha256 %s)\n", out.c_str(),
              static_cast<unsigned long long>(result->bytes), result->sha256.c_str());
  return absl::OkStatus();
}

// Energy ledger of one incident direction (issue 4): per bin, and its mean over the bins.
double BinMean(const google::protobuf::RepeatedField<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / v.size();
}
std::string EnergyJson(const proto::EnergyBalance& e) {
  auto vec = [](const google::protobuf::RepeatedField<double>& v) {
    return std::vector<double>(v.begin(), v.end());
  };
  return JsonObject()
      .Numbers("reflected", vec(e.reflected()))
      .Numbers("transmitted", vec(e.transmitted()))
      .Numbers("absorbed", vec(e.absorbed()))
      .Numbers("cut_off", vec(e.cut_off()))
      .Numbers("lost", vec(e.lost()))
      .str();
}

// Issue 31 item 3: which thetas `--theta auto` chose and why (null without it).
std::string ThetaAutoJson(const proto::SamplingPlan& plan) {
  if (!plan.has_theta_auto()) return "null";
  const proto::ThetaAuto& a = plan.theta_auto();
  std::vector<std::string> choices;
  for (const proto::ThetaChoice& c : plan.theta_choices()) {
    JsonObject j;
    j.Number("theta_deg", c.theta_deg()).Integer("pass", c.pass()).String("outcome", c.outcome());
    if (c.pass() > 0) {
      j.Number("lo_deg", c.lo_deg())
          .Number("hi_deg", c.hi_deg())
          .Number("error", c.error())
          .Number("albedo_error", c.albedo_error())
          .Number("lobe_error", c.lobe_error());
    }
    choices.push_back(j.str());
  }
  return JsonObject()
      .Numbers("start_deg", std::vector<double>(a.start_deg().begin(), a.start_deg().end()))
      .Integer("max_angles", a.max_angles())
      .Number("min_spacing_deg", a.min_spacing_deg())
      .Number("target_error", plan.target_error())
      .Integer("angles", plan.theta_deg_size())
      .Raw("choices", internal::JsonArray(choices))
      .str();
}

void PrintThetaAuto(const proto::SamplingPlan& plan) {
  if (!plan.has_theta_auto()) return;
  const proto::ThetaAuto& a = plan.theta_auto();
  std::printf(
      "theta auto   %d angles from %s (at most %u, min spacing %g deg), interpolation error "
      "target %g:\n",
      plan.theta_deg_size(), absl::StrJoin(a.start_deg(), ",").c_str(), a.max_angles(),
      a.min_spacing_deg(), plan.target_error());
  for (const proto::ThetaChoice& c : plan.theta_choices()) {
    if (c.pass() == 0) {
      std::printf("             %-8g pass 0  start\n", c.theta_deg());
      continue;
    }
    std::printf(
        "             %-8g pass %u  midpoint of [%g, %g]: error %.3g (albedo %.3g, lobe %.3g) "
        "-> %s\n",
        c.theta_deg(), c.pass(), c.lo_deg(), c.hi_deg(), c.error(), c.albedo_error(),
        c.lobe_error(), c.outcome().c_str());
  }
}

absl::Status CmdInfo(const Options& o) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(o.db);
  if (!db.ok()) return db.status();
  absl::StatusOr<storage::DatabaseInfo> info = storage::InspectBrdfDatabase(o.db);
  if (!info.ok()) return info.status();
  absl::StatusOr<std::string> sha256 = storage::FileSha256(o.db);
  if (!sha256.ok()) return sha256.status();
  const proto::BrdfSphere& sphere = db->sphere;
  const std::vector<double> nm(sphere.wavelength_nm().begin(), sphere.wavelength_nm().end());
  // Where coherence ends (issue 25): how the tracer treated each layer for this job's bins.
  const std::vector<worker::LayerCoherence> coherence =
      worker::ClassifyLayers(db->material, proto::WavelengthBins(proto::WithDefaults(db->plan)));
  auto trace_name = [](worker::LayerCoherence::Trace t) {
    switch (t) {
      case worker::LayerCoherence::Trace::kExactTree:
        return "exact_tree";
      case worker::LayerCoherence::Trace::kCoherentStack:
        return "coherent_stack";
      case worker::LayerCoherence::Trace::kIncoherent:
        break;
    }
    return "incoherent";
  };
  // Orientation (issue 26 item 4): what the database records (BrdfSphere.orientation); a file
  // written before issue 26 records none, so it is named by the rule it was traced with, and its
  // queries read as they always did (one sampled azimuth: isotropic).
  bool one_phi = true;
  for (const proto::IncidentSample& s : sphere.incident()) {
    one_phi &= s.incident().phi_deg() == sphere.incident(0).incident().phi_deg();
  }
  const bool recorded = sphere.orientation() != proto::ORIENTATION_UNRECORDED;
  const proto::Orientation kind = recorded                            ? sphere.orientation()
                                  : worker::IsFlatStack(db->material) ? proto::ORIENTATION_FLAT
                                  : proto::LegacyAveragesOrientation(db->plan)
                                      ? proto::ORIENTATION_AVERAGED
                                      : proto::ORIENTATION_FIXED;
  const char* orientation = kind == proto::ORIENTATION_FLAT       ? "flat"
                            : kind == proto::ORIENTATION_AVERAGED ? "averaged"
                                                                  : "fixed";
  const bool isotropic = kind != proto::ORIENTATION_FIXED;
  std::string orientation_text =
      kind == proto::ORIENTATION_FLAT ? "flat: isotropic, a flat stack, never turned"
      : kind == proto::ORIENTATION_AVERAGED
          ? "averaged: isotropic, each ray met the tile turned by its own random azimuth (the "
            "BRDF averaged over the sample's orientations)"
          : "fixed: the tile as placed (one realisation, not assumed isotropic)";
  if (one_phi && recorded) {
    orientation_text += isotropic ? "; queries turn any incident azimuth to the sampled one"
                                  : "; one incident azimuth: queries at any other are out of range";
  } else if (!recorded) {
    orientation_text += absl::StrCat(
        " (not recorded: a database written before issue 26, named by its plan",
        one_phi ? "; one incident azimuth, so queries turn any other to it as if isotropic)" : ")");
  }
  if (o.json) {
    std::vector<std::string> layers;
    for (size_t k = 0; k < coherence.size(); ++k) {
      layers.push_back(JsonObject()
                           .String("name", db->material.layers(static_cast<int>(k)).name())
                           .String("trace", trace_name(coherence[k].trace))
                           .Number("fringes", coherence[k].fringes)
                           .String("note", coherence[k].note)
                           .str());
    }
    std::vector<std::string> incident;
    for (const proto::IncidentSample& s : sphere.incident()) {
      // Issue 31: the capture's own error, what --target-error stops on.
      const storage::CaptureError err =
          storage::EstimateCaptureError(s.records(), sphere.wavelength_nm_size());
      incident.push_back(JsonObject()
                             .Number("theta_deg", s.incident().theta_deg())
                             .Number("phi_deg", s.incident().phi_deg())
                             .Integer("rays", static_cast<int64_t>(s.rays()))
                             .Integer("records", s.records_size())
                             .Number("error", err.worst())
                             .Number("albedo_error", err.albedo_worst)
                             .Number("records_error", err.records)
                             .Number("points_error", err.points)
                             .Raw("energy", EnergyJson(s.energy()))
                             .str());
    }
    std::printf("%s\n",
                JsonObject()
                    .String("path", o.db)
                    .Integer("bytes", static_cast<int64_t>(info->file_bytes))
                    .String("sha256", *sha256)
                    .Integer("format_version", info->format_version)
                    .String("material", db->material.name())
                    .String("description", db->material.description())
                    .Numbers("wavelengths_nm", nm)
                    .Number("min_nm", sphere.min_nm())
                    .Number("max_nm", sphere.max_nm())
                    .Raw("incident", internal::JsonArray(incident))
                    .Raw("theta_auto", ThetaAutoJson(db->plan))
                    .Raw("layers", internal::JsonArray(layers))
                    .String("orientation", orientation)
                    .Bool("orientation_recorded", recorded)
                    .Bool("isotropic", isotropic)
                    .Integer("records", static_cast<int64_t>(info->records))
                    .Integer("reflected_records", static_cast<int64_t>(info->reflected_records))
                    .Integer("transmitted_records", static_cast<int64_t>(info->transmitted_records))
                    .Integer("cells", static_cast<int64_t>(info->cells))
                    .Raw("cells_per_level", internal::JsonIntegers(info->cells_per_level))
                    .Raw("records_per_level", internal::JsonIntegers(info->records_per_level))
                    .String("frame", info->frame)
                    .str()
                    .c_str());
    return absl::OkStatus();
  }
  std::printf("file         %s (%llu bytes, format %d)\n", o.db.c_str(),
              static_cast<unsigned long long>(info->file_bytes), info->format_version);
  std::printf("sha256       %s\n", sha256->c_str());
  std::printf("material     %s%s%s\n", db->material.name().c_str(),
              db->material.description().empty() ? "" : ": ", db->material.description().c_str());
  std::printf("wavelengths  %zu bins over %g-%g nm, centres %s nm\n", nm.size(), sphere.min_nm(),
              sphere.max_nm(), absl::StrJoin(nm, " ").c_str());
  std::printf("orientation  %s\n", orientation_text.c_str());
  for (size_t k = 0; k < coherence.size(); ++k) {
    const std::string& name = db->material.layers(static_cast<int>(k)).name();
    std::printf("%s layers[%zu]%s%s: %s\n", k == 0 ? "layers      " : "            ", k,
                name.empty() ? "" : " ", name.c_str(), coherence[k].note.c_str());
  }
  std::printf(
      "incident     %d directions (theta, phi in degrees; rays)%s:\n", sphere.incident_size(),
      db->plan.target_error() > 0 ? absl::StrCat(", target error ", db->plan.target_error()).c_str()
                                  : "");
  for (const proto::IncidentSample& s : sphere.incident()) {
    const storage::CaptureError err =
        storage::EstimateCaptureError(s.records(), sphere.wavelength_nm_size());
    std::printf(
        "             (%g, %g)  %llu rays, %d records, error %.3g (albedo's worst bin %.3g, "
        "point values %.3g; records carrying half the flux %.3g)\n",
        s.incident().theta_deg(), s.incident().phi_deg(), static_cast<unsigned long long>(s.rays()),
        s.records_size(), err.worst(), err.albedo_worst, err.points, err.records);
    const proto::EnergyBalance& e = s.energy();
    std::printf(
        "               energy, mean over bins: reflected %.6g, transmitted %.6g, "
        "absorbed %.6g, cut off %.3g, lost %.3g\n",
        BinMean(e.reflected()), BinMean(e.transmitted()), BinMean(e.absorbed()),
        BinMean(e.cut_off()), BinMean(e.lost()));
  }
  PrintThetaAuto(db->plan);
  std::printf("records      %llu (%llu reflected, %llu transmitted) in %llu cells, %s frame\n",
              static_cast<unsigned long long>(info->records),
              static_cast<unsigned long long>(info->reflected_records),
              static_cast<unsigned long long>(info->transmitted_records),
              static_cast<unsigned long long>(info->cells), info->frame.c_str());
  std::vector<std::string> levels;
  for (size_t l = 0; l < info->cells_per_level.size(); ++l) {
    if (info->cells_per_level[l]) levels.push_back(absl::StrCat(l, ":", info->cells_per_level[l]));
  }
  std::printf("cells/level  %s\n", absl::StrJoin(levels, " ").c_str());
  std::vector<std::string> record_levels;
  for (size_t l = 0; l < info->records_per_level.size(); ++l) {
    if (info->records_per_level[l]) {
      record_levels.push_back(absl::StrCat(l, ":", info->records_per_level[l]));
    }
  }
  std::printf("records/lvl  %s\n", absl::StrJoin(record_levels, " ").c_str());
  std::printf("size         %llu bytes\n", static_cast<unsigned long long>(info->file_bytes));
  return absl::OkStatus();
}

absl::Status CmdAlbedo(const Options& o) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(o.db);
  if (!db.ok()) return db.status();
  absl::StatusOr<storage::Albedo> a = storage::InterpolatedAlbedo(db->sphere, o.theta, o.phi);
  if (!a.ok()) return a.status();
  if (o.json) {
    std::printf("%s\n", JsonObject()
                            .Numbers("wavelengths_nm", a->wavelength_nm)
                            .Numbers("reflectance", a->reflectance)
                            .Numbers("transmittance", a->transmittance)
                            .str()
                            .c_str());
    return absl::OkStatus();
  }
  std::printf("%s: directional-hemispherical albedo at theta %g, phi %g degrees%s\n",
              db->material.name().c_str(), o.theta, o.phi,
              storage::FindIncident(db->sphere, o.theta, o.phi).ok()
                  ? ""
                  : " (interpolated between sampled directions)");
  PrintSpectrumTable(a->wavelength_nm, a->reflectance, a->transmittance, "reflectance",
                     "transmittance");
  return absl::OkStatus();
}

// eval --mueller's output (local and --job alike): `mueller` as [bins][4][4] with --json.
absl::Status PrintMueller(const Options& o, const std::vector<double>& nm,
                          const std::vector<double>& m, const std::string& name,
                          const proto::Direction& in, const proto::Direction& out) {
  const int bins = int(nm.size());
  if (m.size() != 16 * nm.size()) {
    return absl::InternalError(
        absl::StrCat("eval --mueller: ", m.size(), " elements for ", nm.size(), " bins"));
  }
  if (o.json) {
    std::vector<std::string> per_bin;
    for (int b = 0; b < bins; ++b) {
      std::vector<std::string> rows;
      for (int i = 0; i < 4; ++i) {
        rows.push_back(internal::JsonNumbers(
            std::vector<double>(m.begin() + 16 * b + 4 * i, m.begin() + 16 * b + 4 * i + 4)));
      }
      per_bin.push_back(internal::JsonArray(rows));
    }
    std::printf("%s\n", JsonObject()
                            .Numbers("wavelengths_nm", nm)
                            .Raw("mueller", internal::JsonArray(per_bin))
                            .str()
                            .c_str());
    return absl::OkStatus();
  }
  std::printf(
      "%s: Mueller BRDF (1/sr) from (%g, %g) to (%g, %g) degrees, frames s/p of the "
      "planes of incidence and exit\n",
      name.c_str(), in.theta_deg(), in.phi_deg(), out.theta_deg(), out.phi_deg());
  for (int b = 0; b < bins; ++b) {
    std::printf("%7.1f nm", nm[size_t(b)]);
    for (int k = 0; k < 16; ++k) {
      std::printf("%s%11.4g", k % 4 == 0 && k > 0 ? "  |" : " ", m[16 * size_t(b) + size_t(k)]);
    }
    std::printf("\n");
  }
  return absl::OkStatus();
}

// `gonio eval --job ID`: the same pair evaluated by the coordinator (BrdfService.Evaluate, from
// the job's loaded storage::BrdfQuery) instead of a local file.
absl::Status EvalRemote(const Options& o, const proto::Direction& in, const proto::Direction& out) {
  auto brdf = proto::BrdfService::NewStub(MakeChannel(o.coordinator));
  proto::EvaluateRequest request;
  request.set_job_id(o.job);
  *request.add_incoming() = in;
  *request.add_outgoing() = out;
  request.set_mueller(o.mueller);
  proto::EvaluateResponse response;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s =
          RpcStatus(brdf->Evaluate(&context, request, &response), o, absl::StrCat("job ", o.job));
      !s.ok()) {
    return s;
  }
  if (response.value_size() != 1) return absl::InternalError("eval: the reply has no value");
  if (o.mueller) {
    if (response.mueller_size() != 1) return absl::InternalError("eval: the reply has no mueller");
    return PrintMueller(o, {response.wavelength_nm().begin(), response.wavelength_nm().end()},
                        {response.mueller(0).value().begin(), response.mueller(0).value().end()},
                        absl::StrCat("job ", o.job), in, out);
  }
  const std::vector<double> nm(response.wavelength_nm().begin(), response.wavelength_nm().end());
  const std::vector<double> value(response.value(0).value().begin(),
                                  response.value(0).value().end());
  if (o.json) {
    std::printf("%s\n",
                JsonObject().Numbers("wavelengths_nm", nm).Numbers("value", value).str().c_str());
    return absl::OkStatus();
  }
  const bool btdf = out.theta_deg() > 90;
  std::printf("job %s: %s (1/sr) from (%g, %g) to (%g, %g) degrees\n", o.job.c_str(),
              btdf ? "BTDF" : "BRDF", in.theta_deg(), in.phi_deg(), out.theta_deg(), out.phi_deg());
  PrintSpectrumTable(nm, value, {}, btdf ? "btdf" : "brdf", nullptr);
  return absl::OkStatus();
}

// eval --mueller: the Mueller BRDF (4 x 4 per bin, 1/sr; storage/mueller.h's frames) through
// BrdfQuery::EvaluateMueller.
absl::Status EvalMueller(const Options& o, const storage::BrdfDatabase& db,
                         const proto::Direction& in, const proto::Direction& out) {
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db.sphere);
  if (!q.ok()) return q.status();
  if (!(*q)->polarimetric()) {
    return absl::FailedPreconditionError(
        absl::StrCat(o.db,
                     ": eval --mueller: the database holds no Mueller matrices (run it with "
                     "--polarimetric)"));
  }
  const int bins = (*q)->bins();
  std::vector<double> m(16 * size_t(bins));
  if (absl::Status s =
          (*q)->EvaluateMueller(in, DirectionFromAngles(out.theta_deg(), out.phi_deg()), m.data());
      !s.ok()) {
    return s;
  }
  return PrintMueller(o, (*q)->wavelength_nm(), m, db.material.name(), in, out);
}

absl::Status CmdEval(const Options& o) {
  absl::StatusOr<proto::Direction> in = internal::ParseDirection("--in", o.in_dir);
  if (!in.ok()) return in.status();
  absl::StatusOr<proto::Direction> out = internal::ParseDirection("--out", o.out_dir);
  if (!out.ok()) return out.status();
  if (o.db.empty() == o.job.empty()) {
    return absl::InvalidArgumentError("eval: give either a database file DB or --job ID");
  }
  if (!o.job.empty()) {
    return EvalRemote(o, *in, *out);
  }
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(o.db);
  if (!db.ok()) return db.status();
  if (o.mueller) return EvalMueller(o, *db, *in, *out);
  absl::StatusOr<std::vector<double>> value = storage::EvaluateBrdf(db->sphere, *in, *out);
  if (!value.ok()) return value.status();
  const std::vector<double> nm(db->sphere.wavelength_nm().begin(),
                               db->sphere.wavelength_nm().end());
  if (o.json) {
    std::printf("%s\n",
                JsonObject().Numbers("wavelengths_nm", nm).Numbers("value", *value).str().c_str());
    return absl::OkStatus();
  }
  const bool btdf = out->theta_deg() > 90;
  std::printf("%s: %s (1/sr) from (%g, %g) to (%g, %g) degrees%s\n", db->material.name().c_str(),
              btdf ? "BTDF" : "BRDF", in->theta_deg(), in->phi_deg(), out->theta_deg(),
              out->phi_deg(),
              storage::FindIncident(db->sphere, in->theta_deg(), in->phi_deg()).ok()
                  ? ""
                  : " (interpolated between sampled directions)");
  PrintSpectrumTable(nm, *value, {}, btdf ? "btdf" : "brdf", nullptr);
  return absl::OkStatus();
}

absl::Status CmdPresets(const Options& o) {
  std::vector<std::string> entries;
  for (const std::string& name : ListPresets()) {
    absl::StatusOr<proto::Material> m = LoadPreset(name);
    if (!m.ok()) return m.status();  // a broken shipped preset is a bug worth seeing
    if (o.json) {
      entries.push_back(
          JsonObject().String("name", name).String("description", m->description()).str());
    } else {
      std::printf("%-18s  %s\n", name.c_str(), m->description().c_str());
    }
  }
  if (o.json) std::printf("%s\n", internal::JsonArray(entries).c_str());
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------

int ExitCode(const absl::Status& s) {
  switch (s.code()) {
    case absl::StatusCode::kOk:
      return 0;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kAlreadyExists:
      return 2;
    default:
      return 1;
  }
}

// The client is a command-line tool: its stdout carries results (tables, JSON), so the embedded
// coordinator's and worker's logs go to stderr, and only warnings unless asked.
void ConfigureLogging(bool verbose) {
  auto logger = spdlog::stderr_color_mt("gonio");
  spdlog::set_default_logger(logger);
  spdlog::set_level(verbose ? spdlog::level::info : spdlog::level::warn);
}

// RunCommandLine's body. In process (RunCommandForJson) logging is left as the host set it and a
// parse error is returned as INVALID_ARGUMENT rather than printed.
int RunApp(int argc, char** argv, bool in_process, absl::Status* result) {
  CLI::App app{
      "gonio: a virtual goniospectrophotometer. Computes spectral BRDFs and BTDFs of layered\n"
      "materials by tracing polarized, phase-tracking rays (Gondek, Meyer and Newman 1994),\n"
      "embedded (`gonio run`) or on a coordinator and its workers.",
      "gonio"};
  app.set_version_flag("--version", std::string("gonio ") + GONIO_VERSION);
  app.require_subcommand(1);
  app.fallthrough();  // global flags (-v) may follow the subcommand
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "log the embedded coordinator and worker (to stderr)");

  Options o;
  std::function<absl::Status(const Options&)> command;
  const std::string material_help =
      "a protobuf text-format material file, or a preset name (gonio presets)";
  // A coordinator with TLS and tokens (issue 13): global, so they may follow any subcommand.
  proto::ChannelSecurity security;
  app.add_flag("--tls", security.tls, "talk to the coordinator over TLS (system roots)");
  app.add_option("--tls-ca", security.tls_ca, "PEM CA of the coordinator's certificate (TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-cert", security.tls_cert, "PEM client certificate (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", security.tls_key, "PEM key of --tls-cert")->check(CLI::ExistingFile);
  app.add_option("--tls-server-name", security.tls_server_name,
                 "name the coordinator's certificate must carry (default: the address's host)");
  app.add_option("--token-file", security.token_file,
                 "file holding your token (default: $GONIO_TOKEN)")
      ->check(CLI::ExistingFile);
  std::vector<CLI::App*> remote_commands;
  auto add_coordinator = [&](CLI::App* cmd) {
    remote_commands.push_back(cmd);
    cmd->add_option("--coordinator", o.coordinator,
                    "coordinator address (default: $GONIO_COORDINATOR, then localhost:50051)")
        ->type_name("ADDR");
  };
  auto add_json = [&](CLI::App* cmd) { cmd->add_flag("--json", o.json, "print JSON"); };
  auto add = [&](const char* name, const char* help, auto fn) {
    CLI::App* cmd = app.add_subcommand(name, help);
    cmd->callback([&command, fn] { command = fn; });
    return cmd;
  };

  CLI::App* run = add("run", "compute a material's BRDF here, no coordinator needed", CmdRun);
  run->add_option("MATERIAL", o.material, material_help)->required();
  internal::AddSamplingFlags(run, &o.run_sampling);
  run->add_option("-o,--out", o.out, "database to write (default: MATERIAL-NAME.db)");
  run->add_option("--threads", o.threads, "tracing threads (default: all)")->type_name("N");
  run->add_flag("-q,--quiet", o.quiet, "no progress bar");
  run->footer(
      "Examples:\n"
      "  gonio run thin-film-310.5 --theta 0,30,60 --rays 1000 -o film.db\n"
      "  gonio run paint-rough-3 --theta 0,10,20,30,40,50,60,70,80 --rays 2e4 -o paint.db\n"
      "  gonio run my-coating.textproto --wavelengths 40 --branching split");

  CLI::App* submit = add("submit", "submit a job to a coordinator; prints its id", CmdSubmit);
  submit->add_option("MATERIAL", o.material, material_help)->required();
  internal::AddSamplingFlags(submit, &o.submit_sampling);
  submit
      ->add_option("--priority", o.priority,
                   "-100 to 100, default 0: higher leases first, then the older job")
      ->type_name("N");
  add_coordinator(submit);
  add_json(submit);
  submit->footer(
      "Examples:\n"
      "  gonio submit pearl --theta 0,15,30,45,60,75 --rays 1e5 --coordinator host:50051\n"
      "  gonio watch $(gonio submit clearcoat-paint --json | jq -r .job_id)");

  CLI::App* status = add("status", "a job's state and progress", CmdStatus);
  status->add_option("JOB", o.job, "job id")->required();
  add_coordinator(status);
  add_json(status);
  status->footer("Example:\n  gonio status j-0123456789ab --coordinator host:50051 --json");

  CLI::App* list = add("list", "the jobs you may see (an admin: all), oldest first", CmdList);
  list->add_option("--limit", o.list_limit, "one page of at most N jobs (1 to 500)")
      ->type_name("N")
      ->check(CLI::Range(1, 500));
  list->add_option("--page-token", o.page_token, "the page after this token (from the last page)")
      ->type_name("TOKEN");
  add_coordinator(list);
  add_json(list);
  list->footer(
      "Examples:\n"
      "  gonio list --coordinator host:50051\n"
      "  gonio list --limit 50 --page-token TOKEN   # the next page, TOKEN from the last one");

  CLI::App* workers = add("workers", "the workers the coordinator knows", CmdWorkers);
  add_coordinator(workers);
  add_json(workers);
  workers->footer("Example:\n  gonio workers --coordinator host:50051 --json");

  CLI::App* watch =
      add("watch", "follow a job until it ends; exit 0 only if it succeeded", CmdWatch);
  watch->add_option("JOB", o.job, "job id")->required();
  watch
      ->add_option("--reconnect-for", o.reconnect_for,
                   "seconds to keep reconnecting to a coordinator that went away (default 600)")
      ->type_name("SECONDS")
      ->check(CLI::Range(0.0, 1e6));
  add_coordinator(watch);
  watch->footer(
      "Example:\n"
      "  gonio watch j-0123456789ab && gonio download j-0123456789ab -o pearl.db");

  CLI::App* cancel = add("cancel", "cancel a job", CmdCancel);
  cancel->add_option("JOB", o.job, "job id")->required();
  add_coordinator(cancel);
  add_json(cancel);
  cancel->footer("Example:\n  gonio cancel j-0123456789ab --coordinator host:50051");

  CLI::App* download =
      add("download", "fetch a finished job's BRDF database (checksum verified)", CmdDownload);
  download->add_option("JOB", o.job, "job id")->required();
  download->add_option("-o,--out", o.out, "file to write (default: JOB.db)");
  add_coordinator(download);
  download->footer("Example:\n  gonio download j-0123456789ab -o pearl.db && gonio info pearl.db");

  CLI::App* info = add("info", "what a BRDF database holds", CmdInfo);
  info->add_option("DB", o.db, "BRDF database file")->required();
  add_json(info);
  info->footer("Example:\n  gonio info paint.db --json | jq .layers");

  CLI::App* albedo =
      add("albedo", "directional-hemispherical reflectance and transmittance", CmdAlbedo);
  albedo->add_option("DB", o.db, "BRDF database file")->required();
  albedo
      ->add_option("--theta", o.theta,
                   "incident theta, degrees (anywhere in the sampled range: interpolated)")
      ->type_name("T")
      ->required();
  albedo->add_option("--phi", o.phi, "incident phi, degrees (default 0)")->type_name("P");
  add_json(albedo);
  albedo->footer("Example:\n  gonio albedo film.db --theta 45 --json");

  CLI::App* eval = add("eval", "BRDF/BTDF spectrum (1/sr) for a pair of directions", CmdEval);
  eval->add_option("DB", o.db, "BRDF database file (or --job)");
  eval->add_option("--job", o.job, "evaluate on the coordinator, from this finished job")
      ->type_name("ID");
  add_coordinator(eval);
  eval->add_option("--in", o.in_dir,
                   "incident direction THETA,PHI in degrees (anywhere in the sampled range)")
      ->type_name("T,P")
      ->required();
  eval->add_option("--out", o.out_dir, "outgoing direction THETA,PHI (theta > 90: BTDF)")
      ->type_name("T,P")
      ->required();
  eval->add_flag("--mueller", o.mueller,
                 "the Mueller BRDF, 4x4 per bin (1/sr), of a database run with --polarimetric; "
                 "--json prints `mueller` as [bins][4][4]");
  add_json(eval);
  eval->footer(
      "Examples:\n"
      "  gonio eval paint.db --in 30,0 --out 30,180 --json   # the mirror direction\n"
      "  gonio eval glass.db --in 30,0 --out 160,180         # a BTDF direction");

  CLI::App* plot_cmd = add("plot", "BRDF slices, albedo spectrum and hemisphere map as PNG or SVG",
                           [](const Options& opt) {
                             internal::PlotFlags f = opt.plot;
                             f.coordinator = opt.coordinator;
                             return internal::RunPlot(f);
                           });
  internal::AddPlotFlags(plot_cmd, &o.plot);
  add_coordinator(plot_cmd);
  plot_cmd->footer(
      "Examples:\n"
      "  gonio plot paint.db --theta 30 -o paint.png            # slices, map and albedo\n"
      "  gonio plot iridescent.db --theta 40 --log --json -o iridescent.svg");

  CLI::App* presets = add("presets", "the shipped material presets", CmdPresets);
  add_json(presets);
  presets->footer(
      "Examples:\n"
      "  gonio presets\n"
      "  gonio presets --json | jq -r '.[].name'");

  const internal::SelectCommand select = [&command](std::function<absl::Status()> fn) {
    command = [fn](const Options&) { return fn(); };
  };
  internal::AddRenderCommand(&app, select);
  internal::AddGalleryCommand(&app, select);
  internal::AddExportCommand(&app, select);
  internal::AddFitCommand(&app, select);
  internal::AddMeasureCommand(&app, select);
  internal::AddSweepCommand(&app, select);
  internal::AddDesignCommand(&app, select);
  internal::AddLogsCommand(&app, select);
  internal::AddPriorityCommand(&app, select);
  internal::AddIndexCommand(&app, select);
  internal::AddSectionCommand(&app, select);
  internal::AddDeleteCommand(&app, select);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (in_process) {
      *result = absl::InvalidArgumentError(e.what());
      return 2;
    }
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::fprintf(stderr, "gonio: %s\nRun 'gonio --help' for usage.\n", e.what());
    return 2;
  }
  if (!in_process) ConfigureLogging(verbose);
  SetChannelSecurity(security);
  for (CLI::App* cmd : remote_commands) {
    if (!cmd->parsed()) continue;
    if ((cmd == eval && o.job.empty()) || (cmd == plot_cmd && o.plot.job.empty())) continue;
    if (absl::StatusOr<std::shared_ptr<grpc::Channel>> c = MakeCheckedChannel(o.coordinator);
        !c.ok()) {
      std::fprintf(stderr, "gonio: %s\n", std::string(c.status().message()).c_str());
      return 2;
    }
  }
  const absl::Status s = command(o);
  *result = s;
  if (!s.ok() && !in_process) {
    std::fflush(stdout);
    std::fprintf(stderr, "gonio: %s\n", internal::TerminalSafe(std::string(s.message())).c_str());
  }
  return ExitCode(s);
}

}  // namespace

int RunCommandLine(int argc, char** argv) {
  absl::Status status;
  return RunApp(argc, argv, false, &status);
}

absl::StatusOr<std::string> RunCommandForJson(const std::vector<std::string>& args) {
  std::vector<std::string> copy = args;
  copy.insert(copy.begin(), "gonio");
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  std::string json;
  internal::SetJsonCapture(&json);
  absl::Status status;
  RunApp(int(argv.size()), argv.data(), true, &status);
  internal::SetJsonCapture(nullptr);
  if (!status.ok()) return status;
  if (json.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("gonio ", args.empty() ? "" : args[0], ": printed no JSON (give --json)"));
  }
  return json;
}

}  // namespace gonio::client
