#include "paint_util.h"

#include <chrono>
#include <cmath>

#include "gonio/client/presets.h"
#include "gonio/storage/brdf.h"
#include "gonio/worker/tracer.h"

namespace gonio::paints {

const std::vector<std::string>& Section4Presets() {
  static const std::vector<std::string> kNames = {"paint-rough-0",
                                                  "paint-rough-1.5",
                                                  "paint-rough-3",
                                                  "paint-rough-6",
                                                  "paint-particle-80",
                                                  "paint-particle-40",
                                                  "paint-particle-20",
                                                  "paint-particle-10",
                                                  "sunglasses",
                                                  "iridescent-blue",
                                                  "pearl",
                                                  "rough-interface-1.5",
                                                  "rough-interface-3",
                                                  "rough-interface-6"};
  return kNames;
}

absl::StatusOr<proto::Material> Preset(const std::string& name) { return client::LoadPreset(name); }

proto::SamplingPlan OnePlan(double theta_deg, uint64_t rays, uint32_t wavelengths, uint64_t seed,
                            double power_threshold) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta_deg);
  p.set_rays(rays);
  p.set_wavelengths(wavelengths);
  p.set_seed(seed);
  p.set_power_threshold(power_threshold);
  return proto::WithDefaults(p);
}

absl::StatusOr<proto::CaptureTree> Trace(const proto::Material& material,
                                         const proto::SamplingPlan& plan, int threads,
                                         uint32_t task_index) {
  worker::TraceOptions options;
  options.threads = threads;
  return worker::TraceTask(material, plan, task_index, proto::IncidentDirections(plan).at(0),
                           options);
}

absl::StatusOr<proto::BrdfSphere> SphereOf(const proto::Material& material,
                                           const proto::SamplingPlan& plan,
                                           const proto::CaptureTree& tree) {
  proto::CaptureTree t = tree;
  t.set_task_index(0);  // the plan has one direction; a second task index traced it again
  return storage::MergeCaptureTrees(material, plan, {t});
}

absl::StatusOr<std::vector<double>> Reflectance(const proto::Material& material,
                                                const proto::SamplingPlan& plan,
                                                const proto::CaptureTree& tree) {
  absl::StatusOr<proto::BrdfSphere> sphere = SphereOf(material, plan, tree);
  if (!sphere.ok()) return sphere.status();
  const proto::Direction in = proto::IncidentDirections(plan).at(0);
  absl::StatusOr<storage::Albedo> a = storage::ComputeAlbedo(*sphere, in.theta_deg(), in.phi_deg());
  if (!a.ok()) return a.status();
  return a->reflectance;
}

std::vector<double> EnergyResidual(const proto::EnergyBalance& e) {
  std::vector<double> r(e.reflected_size());
  for (int b = 0; b < e.reflected_size(); ++b) {
    r[b] = e.reflected(b) + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b) - 1.0;
  }
  return r;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double SecondsSince(double start) { return Now() - start; }

std::vector<double> ReflectanceError(const proto::CaptureTree& t) {
  std::vector<double> var(t.wavelength_nm_size(), 0.0);
  for (const proto::CellRecord& r : t.records()) {
    if (r.transmitted()) continue;
    for (int b = 0; b < r.variance_size(); ++b) var[b] += r.variance(b);
  }
  for (double& v : var) v = std::sqrt(v);
  return var;
}

}  // namespace gonio::paints
