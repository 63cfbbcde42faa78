#include "sweep_command.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "farm_jobs.h"
#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "gonio/client/remote.h"
#include "gonio/instruments/measure.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/sweep/field_path.h"
#include "gonio/sweep/grid.h"
#include "json_output.h"
#include "json_writer.h"
#include "measure_command.h"
#include "progress.h"
#include "sampling_flags.h"

namespace gonio::client::internal {
namespace {

struct SweepFlags {
  std::string material, out_dir, coordinator;
  std::vector<std::string> sets;
  SamplingFlags sampling;
  CLI::Option* coordinator_opt = nullptr;
  int threads = 0, samples = 1 << 14;
  bool json = false, quiet = false;
};

struct Run {
  const sweep::Variant* variant;
  std::string database;
  std::optional<instruments::Readings> readings;
};

// The readings the plan's incident angles allow: gloss with 20, 60 and 85, multi-angle colour
// with 45, the specular colour at whatever thetas there are.
absl::StatusOr<std::optional<instruments::Readings>> MeasureWhatItCan(const std::string& path,
                                                                      int samples) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  if (!q.ok()) return q.status();
  auto has = [&](double t) { return storage::FindIncident(db->sphere, t, 0).ok(); };
  instruments::MeasureOptions o;
  o.samples = samples;
  o.gloss = has(20) && has(60) && has(85);
  o.multiangle = has(instruments::kMultiAngleIncidenceDeg);
  absl::StatusOr<instruments::Readings> r = instruments::Measure(**q, o);
  if (!r.ok()) return r.status();
  return std::optional<instruments::Readings>(*r);
}

std::string ValueJson(const proto::Material& m, const std::string& field, const std::string& v) {
  absl::StatusOr<double> x = sweep::GetNumber(m, field);
  return x.ok() ? JsonNumber(*x) : JsonString(v);
}

std::string SweepJson(const std::string& material, const std::string& sweep_id,
                      const std::vector<sweep::Parameter>& params, const std::vector<Run>& runs) {
  std::vector<std::string> fields, rows;
  for (const sweep::Parameter& p : params) fields.push_back(JsonString(p.field));
  for (const Run& r : runs) {
    JsonObject values;
    for (size_t k = 0; k < params.size(); ++k) {
      values.Raw(params[k].field,
                 ValueJson(r.variant->material, params[k].field, r.variant->values[k]));
    }
    rows.push_back(
        JsonObject()
            .Raw("value", ValueJson(r.variant->material, params[0].field, r.variant->values[0]))
            .Raw("values", values.str())
            .String("database", r.database)
            .Raw("measure", r.readings ? ReadingsJson(*r.readings) : "null")
            .str());
  }
  return JsonObject()
      .String("material", material)
      .Raw("sweep_id", sweep_id.empty() ? "null" : JsonString(sweep_id))
      .Raw("parameters", JsonArray(fields))
      .Raw("runs", JsonArray(rows))
      .str();
}

std::string Csv(const std::vector<sweep::Parameter>& params, const std::vector<Run>& runs) {
  std::vector<std::string> header;
  for (const sweep::Parameter& p : params) header.push_back(p.field);
  header.push_back("database");
  const instruments::Readings* first = nullptr;
  for (const Run& r : runs) {
    if (r.readings) first = &*r.readings;
  }
  if (first) {
    for (const auto& [angle, gu] : first->gloss) header.push_back("gloss_" + angle);
    if (first->flop_index) header.push_back("flop_index");
    if (first->multiangle) {
      for (double a : first->multiangle->aspecular_deg) {
        for (const char* c : {"L", "a", "b"}) header.push_back(absl::StrCat(c, "_", a));
      }
    }
    for (const instruments::SpecularColour& s : first->specular) {
      for (const char* c : {"L", "a", "b"}) {
        header.push_back(absl::StrCat("specular_", c, "_", s.theta_deg));
      }
    }
  }
  std::string out = absl::StrJoin(header, ",") + "\n";
  for (const Run& r : runs) {
    std::vector<std::string> row = r.variant->values;
    row.push_back(r.database);
    if (r.readings) {
      for (const auto& [angle, gu] : r.readings->gloss) row.push_back(absl::StrFormat("%.6g", gu));
      if (r.readings->flop_index) row.push_back(absl::StrFormat("%.6g", *r.readings->flop_index));
      if (r.readings->multiangle) {
        for (const Lab& c : r.readings->multiangle->lab) {
          for (double x : {c.l, c.a, c.b}) row.push_back(absl::StrFormat("%.6g", x));
        }
      }
      for (const instruments::SpecularColour& s : r.readings->specular) {
        for (double x : {s.lab.l, s.lab.a, s.lab.b}) row.push_back(absl::StrFormat("%.6g", x));
      }
    }
    out += absl::StrJoin(row, ",") + "\n";
  }
  return out;
}

absl::Status WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot write"));
  return absl::OkStatus();
}

absl::Status RunOnCoordinator(const SweepFlags& f, const proto::SamplingPlan& plan,
                              const std::string& sweep_id, std::vector<Run>* runs) {
  std::vector<FarmJob> jobs;
  for (const Run& r : *runs) {
    jobs.push_back({r.variant->material, absl::StrJoin(r.variant->values, ","), r.database});
  }
  return RunJobsOnCoordinator(f.coordinator, plan, sweep_id, jobs, f.quiet);
}

absl::Status RunSweep(SweepFlags f) {
  absl::StatusOr<proto::Material> base = ResolveMaterial(f.material);
  if (!base.ok()) return base.status();
  absl::StatusOr<proto::SamplingPlan> plan = BuildPlan(f.sampling);
  if (!plan.ok()) return plan.status();
  std::vector<sweep::Parameter> params;
  for (const std::string& s : f.sets) {
    absl::StatusOr<sweep::Parameter> p = sweep::ParseSet(s);
    if (!p.ok()) return p.status();
    params.push_back(*p);
  }
  const proto::SamplingPlan full = proto::WithDefaults(*plan);
  // Every variant is built and validated before anything runs or is submitted.
  absl::StatusOr<std::vector<sweep::Variant>> variants =
      sweep::ExpandGrid(*base, params, full.min_nm(), full.max_nm());
  if (!variants.ok()) return variants.status();
  // Coordinator mode when one is named (--coordinator or $GONIO_COORDINATOR); else embedded.
  const char* env = std::getenv("GONIO_COORDINATOR");
  const bool remote = (f.coordinator_opt && f.coordinator_opt->count() > 0) || (env && *env);
  if (remote && f.coordinator.empty()) f.coordinator = DefaultCoordinator();
  std::error_code ec;
  std::filesystem::create_directories(f.out_dir, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(f.out_dir, ": ", ec.message()));
  std::vector<Run> runs;
  std::string sweep_id;  // on a coordinator only
  for (size_t i = 0; i < variants->size(); ++i) {
    runs.push_back(
        {&(*variants)[i],
         (std::filesystem::path(f.out_dir) / absl::StrFormat("variant-%03d.db", i)).string(),
         std::nullopt});
  }
  if (remote) {
    sweep_id = NewSweepId();
    if (absl::Status s = RunOnCoordinator(f, *plan, sweep_id, &runs); !s.ok()) return s;
  } else {
    for (Run& r : runs) {
      ProgressBar bar(stderr);
      absl::StatusOr<EmbeddedResult> result = RunEmbedded(
          r.variant->material, *plan, r.database, f.threads, [&](const proto::JobStatus& s) {
            if (!f.quiet) bar.Update(s);
          });
      bar.Finish();
      if (!result.ok()) {
        return absl::Status(result.status().code(),
                            absl::StrCat("variant ", absl::StrJoin(r.variant->values, ","), ": ",
                                         result.status().message()));
      }
    }
  }
  for (Run& r : runs) {
    absl::StatusOr<std::optional<instruments::Readings>> m =
        MeasureWhatItCan(r.database, f.samples);
    if (!m.ok())
      return absl::Status(m.status().code(), absl::StrCat(r.database, ": ", m.status().message()));
    r.readings = *m;
  }
  const std::string json = SweepJson(base->name(), sweep_id, params, runs);
  const std::string dir = f.out_dir;
  if (absl::Status s = WriteFile((std::filesystem::path(dir) / "sweep.json").string(), json + "\n");
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          WriteFile((std::filesystem::path(dir) / "sweep.csv").string(), Csv(params, runs));
      !s.ok()) {
    return s;
  }
  if (f.json) {
    EmitJson(json);
  } else {
    std::printf("%s", Csv(params, runs).c_str());
    std::printf("wrote %zu databases, sweep.json and sweep.csv in %s\n", runs.size(), dir.c_str());
  }
  return absl::OkStatus();
}

}  // namespace

void AddSweepCommand(CLI::App* app,
                     const std::function<void(std::function<absl::Status()>)>& select) {
  auto f = std::make_shared<SweepFlags>();
  CLI::App* cmd = app->add_subcommand(
      "sweep",
      "one run per variant of a material: each --set 'FIELD=V1,V2,...' names a field path as in "
      "the text format (layers[0].optical_thickness_nm, layers[0].spheres.diameter_um, "
      "layers[0].top.gaussian.rms_height_um, ...) and its values; several --set make a grid. "
      "Embedded, or as jobs on a coordinator when --coordinator or $GONIO_COORDINATOR is given. "
      "Writes DIR/variant-NNN.db, DIR/sweep.json (runs: value, values, database, measure) and "
      "DIR/sweep.csv; every variant is validated before anything runs");
  cmd->add_option("MATERIAL", f->material, "a material file or a preset name")->required();
  cmd->add_option("--set", f->sets, "FIELD=V1,V2,... (repeatable)")->type_name("SPEC")->required();
  AddSamplingFlags(cmd, &f->sampling);
  cmd->add_option("-o,--out", f->out_dir, "directory for the databases and the tables")->required();
  f->coordinator_opt =
      cmd->add_option("--coordinator", f->coordinator,
                      "run the variants as jobs on this coordinator (default: $GONIO_COORDINATOR "
                      "when set, else embedded)")
          ->type_name("ADDR");
  cmd->add_option("--threads", f->threads, "embedded tracing threads (default: all)")
      ->type_name("N");
  cmd->add_option("--samples", f->samples, "importance samples per gloss aperture (default 16384)")
      ->type_name("N");
  cmd->add_flag("--json", f->json, "print sweep.json");
  cmd->add_flag("-q,--quiet", f->quiet, "no progress");
  cmd->footer(
      "Examples:\n"
      "  gonio sweep thin-film-310.5 --set 'layers[0].optical_thickness_nm=250,310.5,370' "
      "--theta 0,45 -o films\n"
      "  gonio plot --sweep films -o films.png");
  cmd->callback([f, select] { select([f] { return RunSweep(*f); }); });
}

}  // namespace gonio::client::internal
