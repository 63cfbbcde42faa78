// Helpers shared by the server tests: a scratch directory, a tiny material and plan, and a
// hand-made capture tree standing in for a worker's result.
#ifndef GONIO_TESTS_SERVER_TEST_UTIL_H_
#define GONIO_TESTS_SERVER_TEST_UTIL_H_

#include <unistd.h>

#include <filesystem>
#include <string>

#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/proto/plan.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"

namespace gonio::testing {

class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "gonio-server-test-XXXXXX").string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline proto::Material FilmMaterial() {
  proto::Material m;
  m.set_name("test-film");
  proto::Layer* l = m.add_layers();
  l->set_index(2.3);
  l->set_optical_thickness_nm(310.5);
  return m;
}

// Three incident directions (theta 0, 30, 60), 4 wavelength bins.
inline proto::SamplingPlan SmallPlan() {
  proto::SamplingPlan p;
  p.add_theta_deg(0);
  p.add_theta_deg(30);
  p.add_theta_deg(60);
  p.set_rays(100);
  p.set_wavelengths(4);
  return p;
}

// Fills a tree's energy ledger from its records, as the tracer would: reflected and transmitted
// the sums of the records' ratios, the rest absorbed, so the ledger sums to 1 (the coordinator
// checks it, storage::CheckCaptureTree).
inline void FillLedger(proto::CaptureTree* t) {
  const int bins = t->wavelength_nm_size();
  proto::EnergyBalance* e = t->mutable_energy();
  e->Clear();
  for (int b = 0; b < bins; ++b) {
    double reflected = 0, transmitted = 0;
    for (const proto::CellRecord& r : t->records()) {
      (r.transmitted() ? transmitted : reflected) += b < r.ratio_size() ? r.ratio(b) : 0.0;
    }
    e->add_reflected(reflected);
    e->add_transmitted(transmitted);
    e->add_absorbed(1.0 - reflected - transmitted);
    e->add_cut_off(0);
    e->add_lost(0);
  }
}

// What a worker would return for task `index` of `plan`: one record in the mirror cell with
// reflectance 0.1 * (index + 1) in every bin, the rest absorbed.
inline proto::CaptureTree FakeTree(const proto::SamplingPlan& plan_in, uint32_t index) {
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  const proto::Direction dir = proto::IncidentDirections(plan)[index];
  proto::CaptureTree t;
  t.set_task_index(index);
  *t.mutable_incident() = dir;
  t.set_rays(plan.rays());
  for (const proto::WavelengthBin& b : proto::WavelengthBins(plan)) {
    t.add_wavelength_nm(b.center_nm);
  }
  proto::CellRecord* r = t.add_records();
  r->set_key(storage::LocateCell(DirectionFromAngles(dir.theta_deg(), dir.phi_deg() + 180), 2));
  r->set_ray_count(plan.rays());
  for (uint32_t b = 0; b < plan.wavelengths(); ++b) {
    r->add_ratio(0.1 * (index + 1));
    r->add_variance(0);
  }
  FillLedger(&t);
  return t;
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_SERVER_TEST_UTIL_H_
