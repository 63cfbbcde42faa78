// Throughput of the tracer against raw Embree (issue 4): traces the Figure 6 paint scene and, in
// the same run, casts the same number of ray segments with the same origins and directions (the
// tracer's own, recorded) through plain rtcIntersect1 on one Embree scene of the same geometries;
// prints segments per second per core for both and their ratio. The tracer asks less of Embree
// than a plain query does: no BVH query inside a sphere (its far side is analytic), and the rough
// top's height field only for segments that reach its band of heights (SampleGeometry::Next).
// The ratio is the tracer's whole cost per segment against Embree's alone, so above 1 would mean
// those savings outweigh everything else the tracer does.
//
//   worker_throughput_bench [--material FILE] [--theta T] [--rays N] [--repeats K]
//                           [--min-ratio R]
//
// The scene (paper 4.1, Figure 6): a 2 mm wide, 1.2 mm deep section of paint, 80 um microspheres
// of index 2.0 (20% by volume, a blue absorption) in a matrix of index 1.3 under a Gaussian top of
// correlation length 20 um and RMS height 3 um, over an ideal black undercoat.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/throughput.h"

namespace {

gonio::proto::Material Figure6Paint() {
  gonio::proto::Material m;
  m.set_name("figure-6-paint");
  m.set_tile_width_um(2000);
  gonio::proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(1200);
  gonio::proto::GaussianRough* g = l->mutable_top()->mutable_gaussian();
  g->set_rms_height_um(3);
  g->set_correlation_length_um(20);
  g->set_seed(1994);
  gonio::proto::PigmentSpheres* s = l->mutable_spheres();
  s->set_diameter_um(80);
  s->set_index(2.0);
  s->set_volume_fraction(0.2);
  s->set_seed(1994);
  const double nm[] = {380, 460, 530, 600, 700, 780};
  const double alpha[] = {0.006, 0.001, 0.02, 0.035, 0.03, 0.015};
  for (int i = 0; i < 6; ++i) {
    s->mutable_absorption()->add_wavelength_nm(nm[i]);
    s->mutable_absorption()->add_value(alpha[i]);
  }
  m.mutable_backing()->set_kind(gonio::proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  std::string material_file;
  // Issue 9's target, enforced by default (issue 10 item 9): exit 1 below it.
  double theta = 30.0, min_ratio = 0.9;
  long rays = 3000, repeats = 3;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--material") && has_value) {
      material_file = argv[++i];
    } else if (!std::strcmp(argv[i], "--theta") && has_value) {
      theta = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--rays") && has_value) {
      rays = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--repeats") && has_value) {
      repeats = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--min-ratio") && has_value) {
      min_ratio = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: %s [--material FILE] [--theta T] [--rays N] [--repeats K] "
                   "[--min-ratio R]\n",
                   argv[0]);
      return 2;
    }
  }
  gonio::proto::Material material = Figure6Paint();
  if (!material_file.empty()) {
    absl::StatusOr<gonio::proto::Material> m = gonio::proto::LoadMaterialFile(material_file);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", std::string(m.status().message()).c_str());
      return 1;
    }
    material = *m;
  }
  gonio::proto::SamplingPlan plan;
  plan.add_theta_deg(theta);
  plan.set_rays(static_cast<uint64_t>(rays));
  // The tree every figure of issues 4 and 9 was measured on (`--branching split`: 8 splits, 178
  // segments a ray). The default tree since (one path a ray, 29 segments) spreads the per-ray
  // costs over fewer segments: its ratio is ~0.03 lower.
  plan.set_scatter_splits(8);
  plan.set_surface_splits(false);
  plan.set_platelet_splits(1);
  gonio::proto::Direction incident;
  incident.set_theta_deg(theta);
  absl::StatusOr<gonio::worker::ThroughputReport> r =
      gonio::worker::MeasureThroughput(material, plan, incident, static_cast<int>(repeats));
  if (!r.ok()) {
    std::fprintf(stderr, "%s\n", std::string(r.status().message()).c_str());
    return 1;
  }
  std::printf(
      "scene %s, theta %g deg, %llu incident rays, %llu segments (%.1f per ray), "
      "raw Embree hits %llu\n",
      material.name().c_str(), theta, static_cast<unsigned long long>(r->rays),
      static_cast<unsigned long long>(r->segments), static_cast<double>(r->segments) / r->rays,
      static_cast<unsigned long long>(r->raw_hits));
  std::printf("tracer     %.3g segments/s per core (%.3f s CPU, %.3f s wall)\n", r->tracer_rate(),
              r->tracer_seconds, r->tracer_wall_seconds);
  std::printf("raw Embree %.3g segments/s per core (%.3f s CPU, %.3f s wall)\n", r->embree_rate(),
              r->embree_seconds, r->embree_wall_seconds);
  std::printf("ratio      %.3f (target >= %.2g)\n", r->ratio(), min_ratio);
  if (r->segments <= r->rays || r->raw_hits == 0 || !(r->ratio() >= min_ratio)) {
    std::fprintf(stderr, "implausible figures (or ratio below --min-ratio %g)\n", min_ratio);
    return 1;
  }
  return 0;
}
