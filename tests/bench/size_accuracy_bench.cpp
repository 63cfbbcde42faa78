// Size against accuracy of the capture sphere (paper 3.2): the adaptive sphere against a uniform
// subdivision of the same maximum depth, for one material traced with the real tracer -- a clear
// layer over a grey Lambertian reflector (a specular spike plus diffuse light shaped by the
// layer's Fresnel transmission). Both are measured against two references: the closed form of
// that BRDF (the limit of infinitely many rays) and a traced run with ten times the rays, kept
// at full uniform resolution. Prints the database sizes, the RMS BRDF errors and their ratios,
// and exits non-zero unless the adaptive sphere is at least 10x smaller at equal or lower error.
//
//   storage_size_accuracy_bench [--rays N] [--reference-rays N] [--max-level L] [--theta T]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/worker/tracer.h"

namespace gonio {
namespace {

constexpr double kIndex = 1.5, kRho = 0.5, kThicknessUm = 1.0;
constexpr int kBins = 8;

proto::Material Material() {
  proto::Material m;
  m.set_name("clear-over-lambertian");
  proto::Layer* l = m.add_layers();
  l->set_index(kIndex);
  l->set_thickness_um(kThicknessUm);
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m.mutable_backing()->mutable_reflectance()->add_wavelength_nm(550);
  m.mutable_backing()->mutable_reflectance()->add_value(kRho);
  return m;
}

// Unpolarised Fresnel reflectance from medium n1 into n2 at incidence theta (radians).
double Fresnel(double n1, double n2, double theta) {
  const double ci = std::cos(theta), st = n1 / n2 * std::sin(theta);
  if (st >= 1) return 1.0;
  const double ct = std::sqrt(1 - st * st);
  const double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  const double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
  return 0.5 * (rs * rs + rp * rp);
}

// The diffuse BRDF of a Lambertian reflector (albedo rho) under a smooth clear layer of index n:
// light gets in with T(theta_i), is reflected diffusely, bounces between the reflector and the
// layer's top (internal hemispherical reflectance r_i, the Lambertian depolarising each time)
// and gets out with T(theta_o), its radiance divided by n^2 on the way:
//   f = T(theta_i) T(theta_o) rho / (pi n^2 (1 - rho r_i)).
double ClosedForm(double theta_i, double theta_o) {
  static const double r_i = [] {
    double sum = 0;
    constexpr int kSteps = 200000;
    for (int k = 0; k < kSteps; ++k) {
      const double t = (k + 0.5) / kSteps * (kPi / 2);
      sum += Fresnel(kIndex, 1.0, t) * 2 * std::cos(t) * std::sin(t) * (kPi / 2) / kSteps;
    }
    return sum;
  }();
  return (1 - Fresnel(1.0, kIndex, theta_i)) * (1 - Fresnel(1.0, kIndex, theta_o)) * kRho /
         (kPi * kIndex * kIndex * (1 - kRho * r_i));
}

struct Run {
  std::string name;
  proto::BrdfSphere sphere;
  uint64_t bytes = 0;
  size_t records = 0;
  int deepest = 0;
  double seconds = 0;
};

Run Trace(const std::string& name, uint64_t rays, double theta, uint32_t max_level, bool uniform,
          const std::string& dir) {
  const auto t0 = std::chrono::steady_clock::now();
  proto::SamplingPlan plan;
  plan.add_theta_deg(theta);
  plan.set_rays(rays);
  plan.set_wavelengths(kBins);
  plan.set_power_threshold(1e-4);
  plan.set_max_level(max_level);
  if (uniform) {  // every cell with light split down to max_level: no criterion at all
    plan.set_subdivision_tolerance(1e-12);
    plan.set_subdivision_significance(1);
    plan.set_min_rays_per_cell(1);
  }
  plan = proto::WithDefaults(plan);
  worker::TraceOptions options;
  options.threads = 2;
  const proto::Material m = Material();
  absl::StatusOr<proto::CaptureTree> tree =
      worker::TraceTask(m, plan, 0, proto::IncidentDirections(plan)[0], options);
  if (!tree.ok()) {
    std::fprintf(stderr, "trace: %s\n", std::string(tree.status().message()).c_str());
    std::exit(2);
  }
  Run run;
  run.name = name;
  storage::BrdfDatabase db;
  db.material = m;
  db.plan = plan;
  absl::StatusOr<proto::BrdfSphere> sphere = storage::MergeCaptureTrees(m, plan, {*tree});
  if (!sphere.ok()) std::exit(2);
  db.sphere = *sphere;
  const std::string path = dir + "/" + name + ".db";
  if (!storage::WriteBrdfDatabase(path, db).ok()) std::exit(2);
  run.bytes = std::filesystem::file_size(path);
  std::filesystem::remove(path);
  run.sphere = std::move(db.sphere);
  for (const proto::CellRecord& r : run.sphere.incident(0).records()) {
    ++run.records;
    run.deepest = std::max(run.deepest, storage::KeyLevel(r.key()));
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

}  // namespace
}  // namespace gonio

int main(int argc, char** argv) {
  using namespace gonio;
  uint64_t rays = 1000000, reference_rays = 10000000;
  uint32_t max_level = 6;
  double theta = 30;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--rays")) rays = std::strtoull(argv[i + 1], nullptr, 10);
    if (!std::strcmp(argv[i], "--reference-rays")) {
      reference_rays = std::strtoull(argv[i + 1], nullptr, 10);
    }
    if (!std::strcmp(argv[i], "--max-level")) max_level = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--theta")) theta = std::atof(argv[i + 1]);
  }
  const std::string dir = std::filesystem::temp_directory_path().string();
  std::printf(
      "material: clear layer (n %.2f, %.1f um) over a Lambertian (rho %.2f); theta_i %g; "
      "%u bins; max level %u\n",
      kIndex, kThicknessUm, kRho, theta, kBins, max_level);
  const Run adaptive = Trace("adaptive", rays, theta, max_level, false, dir);
  const Run uniform = Trace("uniform", rays, theta, max_level, true, dir);
  const Run reference = Trace("reference", reference_rays, theta, max_level, true, dir);

  // Outgoing directions stratified in projected solid angle (where the light goes), outside a
  // 2 degree cone about the mirror direction: the spike is a delta that both spheres put into the
  // same level-cap cells at the pole, compared on its own below.
  proto::Direction in;
  in.set_theta_deg(theta);
  absl::StatusOr<storage::IncidentBrdf> fa = storage::IncidentBrdf::Create(adaptive.sphere, in);
  absl::StatusOr<storage::IncidentBrdf> fu = storage::IncidentBrdf::Create(uniform.sphere, in);
  absl::StatusOr<storage::IncidentBrdf> fr = storage::IncidentBrdf::Create(reference.sphere, in);
  if (!fa.ok() || !fu.ok() || !fr.ok()) return 2;
  const Vec3 mirror = DirectionFromAngles(theta, 180);
  constexpr int kGrid = 200;
  double sq[2][2] = {{0, 0}, {0, 0}};  // [adaptive, uniform][closed form, traced reference]
  double ref_sq = 0, mean_f = 0;
  int n = 0;
  for (int i = 0; i < kGrid; ++i) {
    for (int j = 0; j < kGrid; ++j) {
      const double u1 = (i + 0.5) / kGrid, u2 = (j + 0.5) / kGrid;
      const double r = std::sqrt(u1), phi = 2 * kPi * u2;
      const Vec3 out(r * std::cos(phi), r * std::sin(phi), std::sqrt(1 - u1));
      if (Dot(out, mirror) > std::cos(Radians(2.0))) continue;
      const double exact = ClosedForm(Radians(theta), std::acos(out.z));
      const std::vector<double> va = fa->Evaluate(out), vu = fu->Evaluate(out),
                                vr = fr->Evaluate(out);
      for (int b = 0; b < kBins; ++b) {
        sq[0][0] += (va[b] - exact) * (va[b] - exact);
        sq[1][0] += (vu[b] - exact) * (vu[b] - exact);
        sq[0][1] += (va[b] - vr[b]) * (va[b] - vr[b]);
        sq[1][1] += (vu[b] - vr[b]) * (vu[b] - vr[b]);
        ref_sq += (vr[b] - exact) * (vr[b] - exact);
        mean_f += exact;
        ++n;
      }
    }
  }
  auto rms = [&](double s) { return std::sqrt(s / n); };
  mean_f /= n;
  const double albedo_exact = [&] {
    double sum = 0;
    constexpr int kSteps = 20000;
    for (int k = 0; k < kSteps; ++k) {
      const double t = (k + 0.5) / kSteps * (kPi / 2);
      sum +=
          ClosedForm(Radians(theta), t) * std::cos(t) * std::sin(t) * 2 * kPi * (kPi / 2) / kSteps;
    }
    return sum + Fresnel(1.0, kIndex, Radians(theta));
  }();

  std::printf("\n%-10s %10s %9s %8s %8s %14s %14s\n", "sphere", "rays", "records", "deepest",
              "seconds", "database", "albedo");
  for (const Run* r : {&adaptive, &uniform, &reference}) {
    const storage::Albedo a = *storage::ComputeAlbedo(r->sphere, theta, 0);
    std::printf("%-10s %10llu %9zu %8d %8.1f %12llu B %14.5f\n", r->name.c_str(),
                static_cast<unsigned long long>(r->name == "reference" ? reference_rays : rays),
                r->records, r->deepest, r->seconds, static_cast<unsigned long long>(r->bytes),
                a.reflectance[0]);
  }
  std::printf("%-10s %10s %9s %8s %8s %14s %14.5f\n", "closed", "", "", "", "", "", albedo_exact);
  std::printf("\nRMS BRDF error (1/sr) over %d direction-bins, mean BRDF %.4f 1/sr:\n", n, mean_f);
  std::printf("  %-10s %16s %20s\n", "", "vs closed form", "vs traced reference");
  std::printf("  %-10s %16.5f %20.5f\n", "adaptive", rms(sq[0][0]), rms(sq[0][1]));
  std::printf("  %-10s %16.5f %20.5f\n", "uniform", rms(sq[1][0]), rms(sq[1][1]));
  std::printf("  (the traced reference itself is %.5f from the closed form)\n", rms(ref_sq));
  // The spike: the ratio of the pole cell (in the capture frame, where Tr put the mirror
  // direction) against Fresnel's reflectance plus the diffuse light through that cell.
  for (const Run* r : {&adaptive, &uniform}) {
    for (const proto::CellRecord& rec : r->sphere.incident(0).records()) {
      if (rec.transmitted() ||
          rec.key() != storage::LocateCell(Vec3(0, 0, 1), storage::KeyLevel(rec.key()))) {
        continue;
      }
      const double diffuse = ClosedForm(Radians(theta), Radians(theta)) *
                             storage::CellProjectedSolidAngle(rec.key()) * std::cos(Radians(theta));
      std::printf("%s pole cell (level %d): ratio %.5f; Fresnel %.5f + diffuse ~%.5f\n",
                  r->name.c_str(), storage::KeyLevel(rec.key()), rec.ratio(0),
                  Fresnel(1.0, kIndex, Radians(theta)), diffuse);
    }
  }
  const double size_ratio = double(uniform.bytes) / double(adaptive.bytes);
  std::printf(
      "\nuniform / adaptive: database %.1fx larger, records %.1fx; error ratio "
      "adaptive / uniform %.3f (closed form), %.3f (traced reference)\n",
      size_ratio, double(uniform.records) / double(adaptive.records), rms(sq[0][0]) / rms(sq[1][0]),
      rms(sq[0][1]) / rms(sq[1][1]));
  const bool ok = adaptive.deepest == uniform.deepest && size_ratio >= 10 && sq[0][0] <= sq[1][0] &&
                  sq[0][1] <= sq[1][1];
  std::printf("%s: the adaptive sphere (max depth %d) is %s10x smaller at %s error\n",
              ok ? "PASS" : "FAIL", adaptive.deepest, size_ratio >= 10 ? "at least " : "NOT ",
              sq[0][0] <= sq[1][0] && sq[0][1] <= sq[1][1] ? "equal or lower" : "HIGHER");
  return ok ? 0 : 1;
}
