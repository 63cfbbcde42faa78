#include "fit_command.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "gonio/fit/fit.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "json_writer.h"

namespace gonio::client::internal {
namespace {

struct FitFlags {
  std::string db;
  std::string model = "beckmann";
  double max_theta = 85;
  int threads = 2;
  bool json = false;
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

std::string FitJson(const fit::FitResult& r) {
  std::vector<std::string> albedo;
  for (const fit::AlbedoComparison& a : r.albedo) {
    albedo.push_back(JsonObject()
                         .Number("theta_deg", a.theta_deg)
                         .Number("phi_deg", a.phi_deg)
                         .Numbers("database", a.database)
                         .Numbers("fit", a.fit)
                         .str());
  }
  return JsonObject()
      .String("model", fit::DistributionName(r.distribution))
      .Number("alpha", r.alpha)
      .Number("index", r.index)
      .Number("relative_index", r.eta)
      .Numbers("wavelengths_nm", r.wavelength_nm)
      .Numbers("diffuse", r.diffuse)
      .Number("rms_error", r.rms_error)
      .Number("rms_error_per_sr", r.rms_error_per_sr)
      .Number("chi2_per_dof", r.chi2_per_dof)
      .Integer("cells", r.cells)
      .Integer("residuals", r.residuals)
      .Bool("converged", r.converged)
      .Bool("alpha_at_bound", r.alpha_at_bound)
      .Bool("index_at_bound", r.eta_at_bound)
      .Raw("albedo", JsonArray(albedo))
      .str();
}

void PrintFit(const std::string& material, const fit::FitResult& r) {
  std::printf(
      "%s: %s microfacet reflection + Lambertian diffuse, fitted to %zu incident "
      "directions (%d cells, %d residuals)%s\n",
      material.c_str(), fit::DistributionName(r.distribution).c_str(), r.albedo.size(), r.cells,
      r.residuals, r.converged ? "" : " (the solver stopped before converging)");
  std::printf("alpha        %.4f%s\n", r.alpha, r.alpha_at_bound ? "  (at its bound)" : "");
  std::printf("index        %.4f%s  (relative to the medium above: %.4f)\n", r.index,
              r.eta_at_bound ? "  (at its bound)" : "", r.eta);
  std::printf("rms error    %.2f%% relative, %.4g 1/sr\n", 100 * r.rms_error, r.rms_error_per_sr);
  std::printf("chi2/dof     %.3g\n", r.chi2_per_dof);
  std::printf("%10s  %14s\n", "lambda_nm", "diffuse_albedo");
  for (size_t b = 0; b < r.diffuse.size(); ++b) {
    std::printf("%10.1f  %14.6f\n", r.wavelength_nm[b], r.diffuse[b]);
  }
  std::printf("directional-hemispherical reflectance, mean over bins:\n");
  std::printf("%9s  %7s  %10s  %10s  %8s\n", "theta_deg", "phi_deg", "database", "fit", "fit/db-1");
  for (const fit::AlbedoComparison& a : r.albedo) {
    const double db = Mean(a.database), f = Mean(a.fit);
    std::printf("%9g  %7g  %10.6f  %10.6f  %+7.2f%%\n", a.theta_deg, a.phi_deg, db, f,
                db > 0 ? 100 * (f / db - 1) : 0.0);
  }
}

absl::Status RunFit(const FitFlags& flags) {
  absl::StatusOr<fit::Distribution> d = fit::ParseDistribution(flags.model);
  if (!d.ok()) return d.status();
  if (!(flags.max_theta > 0 && flags.max_theta <= 90)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--max-theta: %g is not in (0, 90] degrees", flags.max_theta));
  }
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(flags.db);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> query =
      storage::BrdfQuery::Create(db->sphere);
  if (!query.ok()) return query.status();
  fit::FitOptions options;
  options.distribution = *d;
  options.max_theta_deg = flags.max_theta;
  options.threads = flags.threads;
  absl::StatusOr<fit::FitData> data = fit::CollectFitData(**query, options);
  if (!data.ok()) {
    return absl::Status(data.status().code(),
                        absl::StrCat(flags.db, ": ", data.status().message()));
  }
  absl::StatusOr<fit::FitResult> result = fit::FitBrdf(*data, options);
  if (!result.ok()) return result.status();
  if (flags.json) {
    std::printf("%s\n", FitJson(*result).c_str());
  } else {
    PrintFit(db->material.name(), *result);
  }
  return absl::OkStatus();
}

}  // namespace

void AddFitCommand(CLI::App* app,
                   const std::function<void(std::function<absl::Status()>)>& select) {
  auto f = std::make_shared<FitFlags>();
  CLI::App* cmd = app->add_subcommand(
      "fit",
      "least-squares fit of an analytic BRDF: a rough dielectric microfacet lobe (Walter et al. "
      "2007: roughness alpha, index) plus a Lambertian diffuse albedo per wavelength bin, so a "
      "material can be handed to any renderer. Fitted to the reflected cells of every sampled "
      "incident direction; rms_error is relative (the RMS of f_fit - f_db over the cells, "
      "weighted by projected solid angle, over that of f_db)");
  cmd->add_option("DB", f->db, "BRDF database file")->required();
  cmd->add_option("--model", f->model,
                  "the microfacet distribution: beckmann or ggx (default beckmann)")
      ->type_name("M");
  cmd->add_option("--max-theta", f->max_theta,
                  "leave out incident directions above this theta, degrees (default 85)")
      ->type_name("T");
  cmd->add_option("--threads", f->threads, "solver threads (default 2)")->type_name("N");
  cmd->add_flag("--json", f->json,
                "print JSON: model, alpha, index, relative_index, wavelengths_nm, diffuse, "
                "rms_error, rms_error_per_sr, chi2_per_dof, albedo (database and fit per sampled "
                "direction) and the solver's flags");
  cmd->footer(
      "Examples:\n"
      "  gonio fit paint.db --json | jq '{alpha, index, rms_error}'\n"
      "  gonio fit paint.db --model ggx --max-theta 75");
  cmd->callback([f, select] { select([f] { return RunFit(*f); }); });
}

}  // namespace gonio::client::internal
