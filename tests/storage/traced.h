// Test helper: whole jobs traced with the real tracer and merged into a BRDF database, in
// process (no coordinator), for the physics tests of the capture sphere.
#ifndef GONIO_TESTS_STORAGE_TRACED_H_
#define GONIO_TESTS_STORAGE_TRACED_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "fresnel.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/worker/tracer.h"

namespace gonio::testing {

inline proto::Material Preset(const std::string& name) {
  absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/" + name + ".textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : proto::Material();
}

// A clear non-absorbing layer over a grey Lambertian reflector: a specular reflection from the
// top face plus the diffuse light that comes back out through it.
inline proto::Material ClearOverLambertian(double index, double thickness_um, double rho) {
  proto::Material m;
  m.set_name("clear-over-lambertian");
  proto::Layer* l = m.add_layers();
  l->set_name("clear");
  l->set_index(index);
  l->set_thickness_um(thickness_um);
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m.mutable_backing()->mutable_reflectance()->add_wavelength_nm(550);
  m.mutable_backing()->mutable_reflectance()->add_value(rho);
  return m;
}

inline proto::SamplingPlan MakePlan(std::vector<double> theta, uint64_t rays, uint32_t bins,
                                    std::vector<double> phi = {}) {
  proto::SamplingPlan p;
  for (double t : theta) p.add_theta_deg(t);
  for (double f : phi) p.add_phi_deg(f);
  p.set_rays(rays);
  p.set_wavelengths(bins);
  return proto::WithDefaults(p);
}

// Every task of the plan, traced on `threads` threads.
inline std::vector<proto::CaptureTree> TraceTrees(const proto::Material& m,
                                                  const proto::SamplingPlan& plan,
                                                  int threads = 2) {
  std::vector<proto::CaptureTree> trees;
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  for (uint32_t i = 0; i < dirs.size(); ++i) {
    worker::TraceOptions o;
    o.threads = threads;
    absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(m, plan, i, dirs[i], o);
    EXPECT_TRUE(t.ok()) << t.status();
    if (t.ok()) trees.push_back(std::move(*t));
  }
  return trees;
}

inline storage::BrdfDatabase Merge(const proto::Material& m, const proto::SamplingPlan& plan,
                                   std::vector<proto::CaptureTree> trees) {
  storage::BrdfDatabase db;
  db.material = m;
  db.plan = plan;
  absl::StatusOr<proto::BrdfSphere> s = storage::MergeCaptureTrees(m, plan, std::move(trees));
  EXPECT_TRUE(s.ok()) << s.status();
  if (s.ok()) db.sphere = std::move(*s);
  return db;
}

inline storage::BrdfDatabase TraceJob(const proto::Material& m, const proto::SamplingPlan& plan,
                                      int threads = 2) {
  return Merge(m, plan, TraceTrees(m, plan, threads));
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_STORAGE_TRACED_H_
