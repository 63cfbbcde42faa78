// Writes the binary seeds of the committed fuzz corpus (tests/fuzz/corpus/): real capture trees
// traced by the worker for the fuzz plans (capture_tree/, each prefixed by its plan byte, see
// fuzz_check.h) and a tiny BRDF database merged from them (database/). Run by hand when the
// formats change:
//   cmake --build build --target fuzz_seed_maker && build/bin/fuzz_seed_maker tests/fuzz/corpus
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/worker/tracer.h"

namespace {

using namespace gonio;

bool Write(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
  return bool(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR (tests/fuzz/corpus)\n", argv[0]);
    return 2;
  }
  const std::filesystem::path root(argv[1]);
  std::filesystem::create_directories(root / "capture_tree");
  std::filesystem::create_directories(root / "database");
  const proto::Material film = fuzz::FilmMaterial();
  // A rough dielectric over black (the Figure 6 tops, scaled down to a 40 um tile).
  proto::Material rough;
  rough.set_tile_width_um(40);
  proto::Layer* matrix = rough.add_layers();
  matrix->set_index(1.5);
  matrix->set_thickness_um(10);
  matrix->mutable_top()->mutable_gaussian()->set_rms_height_um(0.3);
  matrix->mutable_top()->mutable_gaussian()->set_correlation_length_um(2);
  matrix->mutable_top()->mutable_gaussian()->set_seed(1994);
  rough.mutable_backing()->set_index(1.5);
  rough.set_name("fuzz-rough");
  if (absl::Status s = proto::ValidateMaterial(rough); !s.ok()) {
    std::fprintf(stderr, "rough material: %s\n", s.ToString().c_str());
    return 1;
  }
  int written = 0;
  for (unsigned which = 0; which < 3; ++which) {
    const proto::SamplingPlan plan = proto::WithDefaults(fuzz::FuzzPlan(which));
    const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
    for (const auto& [name, material] : {std::pair{"film", film}, std::pair{"rough", rough}}) {
      std::vector<proto::CaptureTree> trees;
      for (uint32_t i = 0; i < dirs.size(); ++i) {
        proto::SamplingPlan small = plan;
        worker::TraceOptions o;
        o.threads = 1;
        absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(material, small, i, dirs[i], o);
        if (!t.ok()) {
          std::fprintf(stderr, "trace %s plan %u task %u: %s\n", name, which, i,
                       t.status().ToString().c_str());
          return 1;
        }
        t->set_trace_seconds(0);  // the only field that is not a function of the inputs
        if (absl::Status s = storage::CheckCaptureTree(plan, i, *t); !s.ok()) {
          std::fprintf(stderr, "traced tree fails the check: %s\n", s.ToString().c_str());
          return 1;
        }
        if (i < 2) {
          const std::string file = std::string(name) + "-plan" + std::to_string(which) + "-task" +
                                   std::to_string(i) + ".bin";
          Write(root / "capture_tree" / file, std::string(1, char(which)) + t->SerializeAsString());
          ++written;
        }
        trees.push_back(*std::move(t));
      }
      if (which != 0) continue;
      // The database seeds: plan 0 (three thetas, 4 bins), small enough to fuzz.
      absl::StatusOr<proto::BrdfSphere> sphere =
          storage::MergeCaptureTrees(material, plan, std::move(trees));
      if (!sphere.ok()) {
        std::fprintf(stderr, "merge: %s\n", sphere.status().ToString().c_str());
        return 1;
      }
      storage::BrdfDatabase db{material, plan, *std::move(sphere)};
      const std::filesystem::path out = root / "database" / (std::string(name) + ".db");
      if (absl::Status s = storage::WriteBrdfDatabase(out.string(), db); !s.ok()) {
        std::fprintf(stderr, "write: %s\n", s.ToString().c_str());
        return 1;
      }
      std::printf("%s: %ju bytes\n", out.c_str(), uintmax_t(std::filesystem::file_size(out)));
      ++written;
    }
  }
  std::printf("wrote %d seeds under %s\n", written, root.c_str());
  return 0;
}
