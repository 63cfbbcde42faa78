// Speed of the spectral renderer (issue 8): path samples per second per core on the paper's
// Figure 6 scene (2 x 2 tori of the roughness series under a four-paned window), printed beside
// the cost of the same number of plain Embree rtcIntersect1 calls (camera rays into the same
// scene) measured in the same run, and their ratio. One thread, so the figure is per core.
//
//   render_bench [--rays N] [--size WxH] [--spp N] [DB DB DB DB]
//
// Without databases it traces the four paint-rough presets here (thetas 0-80 by 20, N rays).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/render/renderer.h"
#include "gonio/render/scenes.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/worker/tracer.h"

using namespace gonio;

namespace {

absl::StatusOr<proto::BrdfSphere> TracePreset(const std::string& name, uint64_t rays) {
  absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/" + name + ".textproto");
  if (!m.ok()) return m.status();
  proto::SamplingPlan plan;
  for (double t : {0, 20, 40, 60, 80}) plan.add_theta_deg(t);
  plan.set_rays(rays);
  plan = proto::WithDefaults(plan);
  std::vector<proto::CaptureTree> trees;
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  for (uint32_t i = 0; i < dirs.size(); ++i) {
    worker::TraceOptions o;
    o.threads = 2;
    absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(*m, plan, i, dirs[i], o);
    if (!t.ok()) return t.status();
    trees.push_back(*std::move(t));
  }
  return storage::MergeCaptureTrees(*m, plan, std::move(trees));
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t rays = 2000;
  int width = 64, height = 48, spp = 4;
  std::vector<std::string> dbs;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) {
      rays = std::strtoull(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--size") && i + 1 < argc) {
      std::sscanf(argv[++i], "%dx%d", &width, &height);
    } else if (!std::strcmp(argv[i], "--spp") && i + 1 < argc) {
      spp = std::atoi(argv[++i]);
    } else {
      dbs.push_back(argv[i]);
    }
  }
  std::vector<std::shared_ptr<const render::Bsdf>> materials;
  std::vector<proto::WavelengthBin> bins;
  const char* presets[4] = {"paint-rough-0", "paint-rough-1.5", "paint-rough-3", "paint-rough-6"};
  for (int k = 0; k < 4; ++k) {
    absl::StatusOr<proto::BrdfSphere> sphere;
    if (dbs.size() == 4) {
      absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dbs[k]);
      sphere = db.ok() ? absl::StatusOr<proto::BrdfSphere>(db->sphere) : db.status();
    } else {
      std::fprintf(stderr, "tracing %s (%llu rays per direction)\n", presets[k],
                   static_cast<unsigned long long>(rays));
      sphere = TracePreset(presets[k], rays);
    }
    if (!sphere.ok()) {
      std::fprintf(stderr, "render_bench: %s\n", std::string(sphere.status().message()).c_str());
      return 1;
    }
    absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
        storage::BrdfQuery::Create(*std::move(sphere));
    if (!q.ok()) {
      std::fprintf(stderr, "render_bench: %s\n", std::string(q.status().message()).c_str());
      return 1;
    }
    bins = render::BinsOf(**q);
    materials.push_back(std::make_shared<render::DatabaseBsdf>(*q));
  }
  const render::Scene scene = render::Figure6Layout(materials, bins);
  render::RenderOptions o;
  o.width = width, o.height = height, o.spp = spp, o.threads = 1, o.seed = 1;
  absl::StatusOr<render::RenderedImage> img = render::Render(scene, o);
  if (!img.ok()) {
    std::fprintf(stderr, "render_bench: %s\n", std::string(img.status().message()).c_str());
    return 1;
  }
  absl::StatusOr<render::IntersectTiming> t =
      render::TimeCameraIntersections(scene, width, height, img->paths);
  if (!t.ok()) return 1;
  const double path_rate = img->paths / img->seconds;
  const double isect_rate = img->paths / t->seconds;
  std::printf("Figure 6 scene, %dx%d, %d spp, 1 thread, %zu bins\n", width, height, spp,
              bins.size());
  std::printf(
      "  path samples:     %llu in %.3f s = %.4g per second per core "
      "(%.2f closest-hit + %.2f shadow rays per path)\n",
      static_cast<unsigned long long>(img->paths), img->seconds, path_rate,
      double(img->segments) / img->paths, double(img->shadow_rays) / img->paths);
  std::printf("  rtcIntersect1:    %llu camera rays in %.4f s = %.4g per second (%.0f%% hit)\n",
              static_cast<unsigned long long>(img->paths), t->seconds, isect_rate,
              100.0 * t->hits / img->paths);
  std::printf("  ratio: one path sample costs %.1f rtcIntersect1 calls\n", isect_rate / path_rate);
  return 0;
}
