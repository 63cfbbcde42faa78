#include "design_command.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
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
#include "gonio/design/design.h"
#include "gonio/instruments/measure.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/sweep/field_path.h"
#include "json_output.h"
#include "json_writer.h"
#include "sampling_flags.h"

namespace gonio::client::internal {
namespace {

struct DesignFlags {
  std::string material, target_db, target_json, coordinator, method = "search";
  std::vector<std::string> vary;
  SamplingFlags sampling;
  CLI::Option* coordinator_opt = nullptr;
  int samples = 1 << 14;
  int grid = 9, max_local = 40, threads = 0;
  bool json = false, quiet = false;
};

absl::StatusOr<proto::Material> Apply(const proto::Material& base,
                                      const std::vector<design::Variable>& vars,
                                      const std::vector<double>& x) {
  proto::Material m = base;
  for (size_t k = 0; k < vars.size(); ++k) {
    if (absl::Status s = sweep::SetField(&m, vars[k].field, absl::StrFormat("%.17g", x[k]));
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = proto::ValidateMaterial(m); !s.ok()) return s;
  return m;
}

// Removes the evaluations' databases whatever happens.
struct ScratchDir {
  std::filesystem::path path;
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// The target's text: the JSON itself, or "@path" for a file holding it.
absl::StatusOr<std::string> TargetText(const std::string& arg) {
  if (arg.empty() || arg[0] != '@') return arg;
  std::ifstream in(arg.substr(1));
  if (!in) return absl::NotFoundError(absl::StrCat("--target ", arg, ": cannot read the file"));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs the material at each of `xs` with `plan` into the scratch directory and returns their
// queries in order: embedded one after the other, or on the coordinator all at once as jobs of one
// sweep (`sweep_id`), whose databases are the embedded runs' byte for byte.
struct Runner {
  const DesignFlags& f;
  const proto::Material& base;
  const std::vector<design::Variable>& vars;
  std::filesystem::path scratch;
  std::string sweep_id;  // empty: embedded
  int n = 0;

  absl::StatusOr<std::vector<std::shared_ptr<const storage::BrdfQuery>>> Run(
      const std::vector<std::vector<double>>& xs, const proto::SamplingPlan& plan) {
    std::vector<FarmJob> jobs;
    for (const std::vector<double>& x : xs) {
      absl::StatusOr<proto::Material> m = Apply(base, vars, x);
      if (!m.ok()) return m.status();
      std::vector<std::string> values;
      for (double v : x) values.push_back(absl::StrFormat("%.6g", v));
      jobs.push_back(
          {*m, absl::StrJoin(values, ","), (scratch / absl::StrCat("eval-", n++, ".db")).string()});
    }
    if (!sweep_id.empty()) {
      if (absl::Status s = RunJobsOnCoordinator(f.coordinator, plan, sweep_id, jobs, f.quiet);
          !s.ok()) {
        return s;
      }
    } else {
      for (const FarmJob& job : jobs) {
        absl::StatusOr<EmbeddedResult> r =
            RunEmbedded(job.material, plan, job.database, f.threads, {});
        if (!r.ok()) return r.status();
      }
    }
    std::vector<std::shared_ptr<const storage::BrdfQuery>> queries;
    for (const FarmJob& job : jobs) {
      absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(job.database);
      std::error_code ec;
      std::filesystem::remove(job.database, ec);
      if (!db.ok()) return db.status();
      absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
          storage::BrdfQuery::Create(db->sphere);
      if (!q.ok()) return q.status();
      queries.push_back(*q);
    }
    return queries;
  }
};

std::string PathJson(const std::vector<design::Evaluation>& path) {
  std::vector<std::string> rows;
  for (const design::Evaluation& e : path) {
    rows.push_back(JsonObject()
                       .Numbers("x", e.x)
                       .Number("residual", e.residual)
                       .String("stage", e.stage)
                       .str());
  }
  return JsonArray(rows);
}

void PrintPath(const std::vector<design::Variable>& vars, const design::DesignResult& result) {
  std::printf("%5s  %-7s", "eval", "stage");
  for (const design::Variable& v : vars) std::printf("  %24s", v.field.c_str());
  std::printf("  %12s\n", "residual");
  for (size_t i = 0; i < result.path.size(); ++i) {
    const design::Evaluation& e = result.path[i];
    std::printf("%5zu  %-7s", i + 1, e.stage.c_str());
    for (double x : e.x) std::printf("  %24.6g", x);
    std::printf("  %12.6g\n", e.residual);
  }
  for (size_t k = 0; k < vars.size(); ++k) {
    std::printf("%s = %.6g\n", vars[k].field.c_str(), result.x[k]);
  }
}

absl::Status MakeScratch(ScratchDir* scratch) {
  scratch->path = std::filesystem::temp_directory_path() / absl::StrCat("gonio-design-", getpid());
  std::error_code ec;
  std::filesystem::create_directories(scratch->path, ec);
  if (ec) {
    return absl::PermissionDeniedError(absl::StrCat(scratch->path.string(), ": ", ec.message()));
  }
  return absl::OkStatus();
}

// The coordinator mode, as gonio sweep's: --coordinator or $GONIO_COORDINATOR names one; then the
// evaluations are jobs of one sweep id. Empty: embedded.
std::string SweepIdFor(const DesignFlags& f) {
  const char* env = std::getenv("GONIO_COORDINATOR");
  const bool remote = (f.coordinator_opt && f.coordinator_opt->count() > 0) || (env && *env);
  return remote ? NewSweepId() : std::string();
}

// --target --method surface: design::MinimiseSurface over the readings of runs of `plan` (the
// noise pair's second run with the next seed), then a confirmation run at the optimum with the
// seed after that.
absl::Status SurfaceToReadings(const DesignFlags& f, const std::vector<design::Variable>& vars,
                               const instruments::Readings& target,
                               const instruments::MeasureOptions& options,
                               const proto::SamplingPlan& plan, Runner& runner) {
  absl::StatusOr<design::ReadingVector> target_vector = design::FlattenReadings(target, target);
  if (!target_vector.ok()) return target_vector.status();
  std::vector<instruments::Readings> last;  // of the latest call
  auto run = [&](const std::vector<std::vector<double>>& xs,
                 int seed_offset) -> absl::StatusOr<std::vector<std::vector<double>>> {
    proto::SamplingPlan p = plan;
    p.set_seed(plan.seed() + uint64_t(seed_offset));
    absl::StatusOr<std::vector<std::shared_ptr<const storage::BrdfQuery>>> qs = runner.Run(xs, p);
    if (!qs.ok()) return qs.status();
    std::vector<std::vector<double>> out;
    last.clear();
    for (const auto& q : *qs) {
      absl::StatusOr<instruments::Readings> readings = instruments::Measure(*q, options);
      if (!readings.ok()) return readings.status();
      absl::StatusOr<design::ReadingVector> v = design::FlattenReadings(*readings, target);
      if (!v.ok()) return v.status();
      out.push_back(v->values);
      last.push_back(*readings);
    }
    return out;
  };
  design::SurfaceOptions o;
  o.grid_points = f.grid;
  absl::StatusOr<design::SurfaceResult> result =
      design::MinimiseSurface(vars, run, *target_vector, o);
  if (!result.ok()) return result.status();
  absl::StatusOr<std::vector<std::vector<double>>> confirm = run({result->x}, 2);
  if (!confirm.ok()) return confirm.status();
  const double confirmation = design::ChiSquare(*result, confirm->front());
  absl::StatusOr<design::ReadingsResidual> distance =
      design::ReadingsDistance(last.front(), target);
  if (!distance.ok()) return distance.status();
  const int evaluations = result->evaluations + 1;
  if (f.json) {
    JsonObject values;
    for (size_t k = 0; k < vars.size(); ++k) values.Number(vars[k].field, result->x[k]);
    std::vector<std::string> rows;
    for (const design::SurfaceReading& r : result->readings) {
      rows.push_back(JsonObject()
                         .String("name", r.name)
                         .Number("target", r.target)
                         .Number("fitted", r.fitted)
                         .Number("sigma", r.sigma)
                         .str());
    }
    EmitJson(JsonObject()
                 .String("method", "surface")
                 .Raw("values", values.str())
                 .Number("residual", result->residual)
                 .Number("colour_residual", distance->colour)
                 .Number("gloss_residual", distance->gloss)
                 .Integer("evaluations", evaluations)
                 .Number("confirmation_residual", confirmation)
                 .Raw("readings", JsonArray(rows))
                 .Raw("path", PathJson(result->path))
                 .str());
    return absl::OkStatus();
  }
  design::DesignResult shown;
  shown.x = result->x;
  shown.path = result->path;
  PrintPath(vars, shown);
  std::printf("%-22s  %10s  %10s  %8s\n", "reading", "target", "fitted", "sigma");
  for (const design::SurfaceReading& r : result->readings) {
    std::printf("%-22s  %10.4g  %10.4g  %8.3g\n", r.name.c_str(), r.target, r.fitted, r.sigma);
  }
  std::printf(
      "chi-square per reading %.4g at the fitted optimum after %d runs; confirmation with seed "
      "%llu: %.4g (RMS dE2000 %.4g, gloss sum |dGU|/%g %.4g)\n",
      result->residual, evaluations, static_cast<unsigned long long>(plan.seed() + 2), confirmation,
      distance->colour, design::kGlossUnitsPerDeltaE, distance->gloss);
  return absl::OkStatus();
}

// --target: minimise design::ReadingsDistance from the readings of `gonio measure --json`. Every
// evaluation is an embedded run of the plan the instruments need (theta 20, 60, 85 for gloss, 45
// for colour, phi 0) with the plan flags' rays, wavelengths and seed, the same for all: common
// random numbers.
absl::Status DesignToReadings(const DesignFlags& f, const proto::Material& base,
                              const std::vector<design::Variable>& vars) {
  absl::StatusOr<std::string> text = TargetText(f.target_json);
  if (!text.ok()) return text.status();
  absl::StatusOr<instruments::Readings> target = instruments::ReadingsFromJson(*text);
  if (!target.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--target: ", target.status().message()));
  }
  instruments::MeasureOptions options;
  options.gloss = !target->gloss.empty();
  options.multiangle = target->multiangle.has_value() || target->hemispherical.has_value();
  options.specular = false;
  options.samples = f.samples;
  if (target->multiangle && target->multiangle->observer == "2") {
    options.observer = Observer::kTwoDegree;
  }
  absl::StatusOr<proto::SamplingPlan> flags_plan = BuildPlan(f.sampling);
  if (!flags_plan.ok()) return flags_plan.status();
  proto::SamplingPlan plan = proto::WithDefaults(*flags_plan);
  plan.clear_theta_deg();
  plan.clear_phi_deg();
  for (double t : instruments::NeededIncidentAngles(options)) plan.add_theta_deg(t);
  if (absl::Status s = proto::ValidatePlan(plan); !s.ok()) return s;
  ScratchDir scratch;
  if (absl::Status s = MakeScratch(&scratch); !s.ok()) return s;
  Runner runner{f, base, vars, scratch.path, SweepIdFor(f)};
  auto run =
      [&](const std::vector<std::vector<double>>& xs,
          const proto::SamplingPlan& p) -> absl::StatusOr<std::vector<design::ReadingsResidual>> {
    absl::StatusOr<std::vector<std::shared_ptr<const storage::BrdfQuery>>> qs = runner.Run(xs, p);
    if (!qs.ok()) return qs.status();
    std::vector<design::ReadingsResidual> out;
    for (const auto& q : *qs) {
      absl::StatusOr<instruments::Readings> readings = instruments::Measure(*q, options);
      if (!readings.ok()) return readings.status();
      absl::StatusOr<design::ReadingsResidual> d = design::ReadingsDistance(*readings, *target);
      if (!d.ok()) return d.status();
      out.push_back(*d);
    }
    return out;
  };
  if (f.method == "surface") return SurfaceToReadings(f, vars, *target, options, plan, runner);
  design::DesignOptions o;
  o.grid_points = f.grid;
  o.max_local = f.max_local;
  std::map<std::vector<double>, design::ReadingsResidual> terms;  // of every evaluation
  absl::StatusOr<design::DesignResult> result = design::Minimise(
      vars,
      design::BatchObjective(
          [&](const std::vector<std::vector<double>>& xs) -> absl::StatusOr<std::vector<double>> {
            absl::StatusOr<std::vector<design::ReadingsResidual>> d = run(xs, plan);
            if (!d.ok()) return d.status();
            std::vector<double> totals;
            for (size_t i = 0; i < xs.size(); ++i) {
              terms[xs[i]] = (*d)[i];
              totals.push_back((*d)[i].total());
            }
            return totals;
          }),
      o);
  if (!result.ok()) return result.status();
  const design::ReadingsResidual* best = &terms.at(result->x);
  proto::SamplingPlan other = plan;
  other.set_seed(plan.seed() + 1);
  absl::StatusOr<std::vector<design::ReadingsResidual>> confirms = run({result->x}, other);
  if (!confirms.ok()) return confirms.status();
  const design::ReadingsResidual* confirm = &confirms->front();
  if (f.json) {
    JsonObject values;
    for (size_t k = 0; k < vars.size(); ++k) values.Number(vars[k].field, result->x[k]);
    EmitJson(JsonObject()
                 .Raw("values", values.str())
                 .Number("residual", result->residual)
                 .Number("colour_residual", best->colour)
                 .Number("gloss_residual", best->gloss)
                 .Integer("evaluations", result->evaluations)
                 .Number("confirmation_residual", confirm->total())
                 .Raw("path", PathJson(result->path))
                 .str());
    return absl::OkStatus();
  }
  PrintPath(vars, *result);
  std::printf(
      "residual %.6g (RMS dE2000 %.4g + gloss sum |dGU|/%g %.4g) after %d evaluations "
      "(confirmation with seed %llu: %.6g)\n",
      result->residual, best->colour, design::kGlossUnitsPerDeltaE, best->gloss,
      result->evaluations, static_cast<unsigned long long>(other.seed()), confirm->total());
  return absl::OkStatus();
}

absl::Status RunDesign(DesignFlags f) {
  if (f.target_json.empty() == f.target_db.empty()) {
    return absl::InvalidArgumentError(
        "design: give either --target-db DB or --target 'MEASURE_JSON' (or @file.json)");
  }
  if (!f.target_db.empty()) {
    for (const CLI::Option* o :
         {f.sampling.theta_opt, f.sampling.phi_opt, f.sampling.rays_opt, f.sampling.wavelengths_opt,
          f.sampling.seed_opt, f.sampling.orientation_opt, f.sampling.branching_opt}) {
      if (o != nullptr && o->count() > 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(o->get_name(),
                         ": plan flags go with --target; with --target-db every "
                         "evaluation runs the target's own plan"));
      }
    }
  }
  if (f.sampling.theta_opt->count() > 0 || f.sampling.phi_opt->count() > 0) {
    return absl::InvalidArgumentError(
        "--theta/--phi: --target runs the instruments' own incident angles (theta 20, 45, 60, 85 "
        "at phi 0)");
  }
  if (f.samples < 1 || f.samples > (1 << 24)) {
    return absl::InvalidArgumentError("--samples: must be in [1, 16777216]");
  }
  if (f.grid < 2 || f.grid > 100) return absl::InvalidArgumentError("--grid: must be in [2, 100]");
  if (f.method != "search" && f.method != "surface") {
    return absl::InvalidArgumentError(
        absl::StrCat("--method: '", f.method, "' is not one of search, surface"));
  }
  if (f.method == "surface" && f.target_json.empty()) {
    return absl::InvalidArgumentError("--method surface: goes with --target (readings)");
  }
  if (f.method == "surface" && f.grid < 3) {
    return absl::InvalidArgumentError("--grid: --method surface needs at least 3 points");
  }
  if (f.max_local < 1 || f.max_local > 1000) {
    return absl::InvalidArgumentError("--max-local: must be in [1, 1000]");
  }
  absl::StatusOr<proto::Material> base = ResolveMaterial(f.material);
  if (!base.ok()) return base.status();
  if (f.coordinator.empty()) f.coordinator = DefaultCoordinator();
  std::vector<design::Variable> vars;
  for (const std::string& v : f.vary) {
    absl::StatusOr<design::Variable> p = design::ParseVary(v);
    if (!p.ok()) return p.status();
    vars.push_back(*p);
  }
  if (vars.empty()) return absl::InvalidArgumentError("--vary: give at least one FIELD=LO:HI");
  // Both ends of every range must make a valid material before anything runs.
  for (const design::Variable& v : vars) {
    if (absl::StatusOr<double> x = sweep::GetNumber(*base, v.field);
        !x.ok() && !absl::IsNotFound(x.status())) {
      return x.status();
    }
    for (double end : {v.lo, v.hi}) {
      proto::Material m = *base;
      absl::Status s = sweep::SetField(&m, v.field, absl::StrFormat("%.17g", end));
      if (s.ok()) s = proto::ValidateMaterial(m);
      if (!s.ok())
        return absl::InvalidArgumentError(absl::StrCat("--vary ", v.field, ": ", s.message()));
    }
  }
  if (!f.target_json.empty()) return DesignToReadings(f, *base, vars);
  absl::StatusOr<storage::BrdfDatabase> target = storage::ReadBrdfDatabase(f.target_db);
  if (!target.ok()) return target.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> tq =
      storage::BrdfQuery::Create(target->sphere);
  if (!tq.ok()) return tq.status();
  ScratchDir scratch;
  if (absl::Status s = MakeScratch(&scratch); !s.ok()) return s;
  Runner runner{f, *base, vars, scratch.path, SweepIdFor(f)};
  // Every evaluation runs the target's own plan, seed included: common random numbers, so two
  // nearby values see the same rays and the objective is smooth in them.
  auto run = [&](const std::vector<std::vector<double>>& xs,
                 const proto::SamplingPlan& plan) -> absl::StatusOr<std::vector<double>> {
    absl::StatusOr<std::vector<std::shared_ptr<const storage::BrdfQuery>>> qs =
        runner.Run(xs, plan);
    if (!qs.ok()) return qs.status();
    std::vector<double> out;
    for (const auto& q : *qs) {
      absl::StatusOr<double> d = design::BrdfDistance(*q, **tq);
      if (!d.ok()) return d.status();
      out.push_back(*d);
    }
    return out;
  };
  design::DesignOptions options;
  options.grid_points = f.grid;
  options.max_local = f.max_local;
  absl::StatusOr<design::DesignResult> result = design::Minimise(
      vars, design::BatchObjective([&](const std::vector<std::vector<double>>& xs) {
        return run(xs, target->plan);
      }),
      options);
  if (!result.ok()) return result.status();
  // A confirmation run at the optimum with another seed: what the residual is without the
  // shared noise.
  proto::SamplingPlan other = target->plan;
  other.set_seed(target->plan.seed() + 1);
  absl::StatusOr<std::vector<double>> confirms = run({result->x}, other);
  if (!confirms.ok()) return confirms.status();
  const double* confirm = &confirms->front();
  if (f.json) {
    JsonObject values;
    for (size_t k = 0; k < vars.size(); ++k) values.Number(vars[k].field, result->x[k]);
    EmitJson(JsonObject()
                 .Raw("values", values.str())
                 .Number("residual", result->residual)
                 .Integer("evaluations", result->evaluations)
                 .Number("confirmation_residual", *confirm)
                 .Raw("path", PathJson(result->path))
                 .str());
    return absl::OkStatus();
  }
  PrintPath(vars, *result);
  std::printf("residual %.6g after %d evaluations (confirmation with seed %llu: %.6g)\n",
              result->residual, result->evaluations, static_cast<unsigned long long>(other.seed()),
              *confirm);
  return absl::OkStatus();
}

}  // namespace

void AddDesignCommand(CLI::App* app,
                      const std::function<void(std::function<absl::Status()>)>& select) {
  auto f = std::make_shared<DesignFlags>();
  CLI::App* cmd = app->add_subcommand(
      "design",
      "inverse design: the values of the --vary fields (FIELD=LO:HI, paths as in gonio sweep) "
      "whose BRDF is closest to a target database's (--target-db: the RMS of the albedo "
      "differences plus that of pi f in the plane of incidence, over the target's incident "
      "directions), or whose instrument readings are closest to a target's (--target, the JSON "
      "of gonio measure --json: the RMS CIEDE2000 over the multi-angle readings plus |dGU|/10 "
      "per gloss angle). A grid pass, then NLopt's BOBYQA; every evaluation an embedded run with "
      "one plan and seed (common random numbers), and a confirmation run with another seed");
  cmd->add_option("MATERIAL", f->material, "a material file or a preset name")->required();
  cmd->add_option("--vary", f->vary, "FIELD=LO:HI (repeatable)")->type_name("SPEC")->required();
  cmd->add_option("--target-db", f->target_db, "the target BRDF database")->type_name("DB");
  cmd->add_option("--target", f->target_json,
                  "target readings: the JSON gonio measure --json prints, or @file.json; each "
                  "evaluation runs theta 20, 45, 60, 85 at phi 0 with the plan flags")
      ->type_name("JSON");
  cmd->add_option("--samples", f->samples, "points per gloss aperture (default 16384)")
      ->type_name("N");
  AddSamplingFlags(cmd, &f->sampling);
  cmd->add_option("--grid", f->grid, "global-pass points per variable (default 9)")->type_name("N");
  cmd->add_option("--max-local", f->max_local, "BOBYQA evaluations after it (default 40)")
      ->type_name("N");
  cmd->add_option("--method", f->method,
                  "search (default): the grid pass then BOBYQA on the runs' residuals; surface "
                  "(with --target): a quadratic fitted to each reading over the grid, each "
                  "reading weighted by its own noise (the fit's residual and two seeds at the "
                  "box's centre), BOBYQA on the fitted chi-square -- for noisy smooth readings "
                  "such as a paint's")
      ->type_name("NAME");
  cmd->add_option("--threads", f->threads, "tracing threads (default: all)")->type_name("N");
  f->coordinator_opt =
      cmd->add_option("--coordinator", f->coordinator,
                      "run the evaluations as jobs on this coordinator: the grid pass all at once, "
                      "as one sweep (default: $GONIO_COORDINATOR when set, else embedded)")
          ->type_name("ADDR");
  cmd->add_flag("-q,--quiet", f->quiet, "no progress (on a coordinator)");
  cmd->add_flag("--json", f->json,
                "print JSON: values {FIELD: value}, residual, evaluations, "
                "confirmation_residual, path (and with --target colour_residual, "
                "gloss_residual; with --method surface also method and readings [{name, "
                "target, fitted, sigma}])");
  cmd->footer(
      "Example:\n"
      "  gonio design paint-rough-3 --vary 'layers[0].top.gaussian.rms_height_um=1:6' "
      "--target-db measured.db --json\n"
      "  gonio design paint-rough-3 --vary 'layers[0].top.gaussian.rms_height_um=1:6' "
      "--vary 'layers[0].spheres.diameter_um=40:120' --target @readings.json --rays 2000 "
      "--method surface --grid 5");
  cmd->callback([f, select] { select([f] { return RunDesign(*f); }); });
}

}  // namespace gonio::client::internal
