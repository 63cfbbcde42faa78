// Fuzz target (c): the coordinator's completion check (storage::CheckCaptureTree) on a
// serialized CaptureTree as it arrives in a worker's CompleteTask. The input's first byte picks
// the plan (fuzz_check.h), the rest is the tree's protobuf wire bytes. The property (issue 13,
// B2: "a bad tree fails that attempt, never the job at merge"): a tree the check accepts, with
// valid trees for the plan's other tasks, merges (storage::MergeCaptureTrees) and writes as a BRDF
// database (storage::WriteBrdfDatabase) that reads back, as the coordinator's merge does. A
// refusal is INVALID_ARGUMENT naming a field.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"

namespace gonio::fuzz {
namespace {

// A plausible result for task `index`: one reflected record in the mirror cell at level 2 with
// reflectance 0.05 in every bin, the rest absorbed (the ledger sums to 1).
proto::CaptureTree ValidTree(const proto::SamplingPlan& plan, uint32_t index) {
  const proto::Direction dir = proto::IncidentDirections(plan)[index];
  proto::CaptureTree t;
  t.set_task_index(index);
  *t.mutable_incident() = dir;
  t.set_rays(plan.rays());
  proto::CellRecord* r = t.add_records();
  r->set_key(storage::LocateCell(DirectionFromAngles(dir.theta_deg(), dir.phi_deg() + 180), 2));
  r->set_ray_count(plan.rays());
  for (const proto::WavelengthBin& b : proto::WavelengthBins(plan)) {
    t.add_wavelength_nm(b.center_nm);
    r->add_ratio(0.05);
    r->add_variance(0.0);
    t.mutable_energy()->add_reflected(0.05);
    t.mutable_energy()->add_transmitted(0.0);
    t.mutable_energy()->add_absorbed(0.95);
    t.mutable_energy()->add_cut_off(0.0);
    t.mutable_energy()->add_lost(0.0);
  }
  return t;
}

std::string TempPath() {
  return (std::filesystem::temp_directory_path() /
          ("gonio-fuzz-capture-" + std::to_string(::getpid()) + ".db"))
      .string();
}

}  // namespace
}  // namespace gonio::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace gonio;
  if (size < 1) return 0;
  const proto::SamplingPlan plan = proto::WithDefaults(fuzz::FuzzPlan(data[0]));
  proto::CaptureTree tree;
  if (!tree.ParseFromArray(data + 1, int(size - 1))) return 0;
  const uint32_t task = tree.task_index();
  const absl::Status s = storage::CheckCaptureTree(plan, task, tree);
  if (!s.ok()) {
    GONIO_FUZZ_CHECK(s.code() == absl::StatusCode::kInvalidArgument, s.ToString());
    GONIO_FUZZ_CHECK(s.message().find(": ") != std::string_view::npos, s.ToString());
    return 0;
  }
  // Accepted: the job's merge and write must succeed with it.
  const size_t tasks = proto::IncidentDirections(plan).size();
  std::vector<proto::CaptureTree> trees;
  for (uint32_t i = 0; i < tasks; ++i) trees.push_back(i == task ? tree : fuzz::ValidTree(plan, i));
  const proto::Material material = fuzz::FilmMaterial();
  absl::StatusOr<proto::BrdfSphere> sphere = storage::MergeCaptureTrees(plan, std::move(trees));
  GONIO_FUZZ_CHECK(sphere.ok(), "accepted tree does not merge: " + sphere.status().ToString() +
                                    "\n" + tree.DebugString());
  storage::BrdfDatabase db;
  db.material = material;
  db.plan = plan;
  db.sphere = *std::move(sphere);
  const std::string path = fuzz::TempPath();
  const absl::Status w = storage::WriteBrdfDatabase(path, db);
  GONIO_FUZZ_CHECK(w.ok(),
                   "accepted tree does not write: " + w.ToString() + "\n" + tree.DebugString());
  absl::StatusOr<storage::BrdfDatabase> back = storage::ReadBrdfDatabase(path);
  std::remove(path.c_str());
  GONIO_FUZZ_CHECK(back.ok(), "written database does not read: " + back.status().ToString());
  GONIO_FUZZ_CHECK(back->sphere.incident_size() == int(tasks), "incident directions lost");
  GONIO_FUZZ_CHECK(back->sphere.incident(int(task)).records_size() == tree.records_size(),
                   "records lost in the round trip\n" + tree.DebugString());
  return 0;
}
