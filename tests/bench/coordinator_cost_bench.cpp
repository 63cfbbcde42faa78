// The coordinator's cost per task as a job grows (issue 14): an embedded `gonio run` of the
// thin-film-310.5 preset with 10 rays per task (tracing is trivial, so the time is the
// coordinator's: leases, completions, watchers, the merge) at 1,000 and 10,000 tasks.
// Prints wall and CPU milliseconds per task for each size and the ratio large/small, which
// should stay within 1.2 when the per-task cost is flat.
//   cmake --build BUILD --target coordinator_cost_bench && BUILD/bin/coordinator_cost_bench [N ...]
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "spdlog/spdlog.h"

namespace {

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// A grid of about n incident directions: 100 phi values (or fewer) times enough theta values.
// Theta stays below 60 degrees: near grazing incidence a 10-ray task of this film costs the
// tracer up to a hundred times more (about 340 ms at 88 degrees against 3 ms at 45), which would
// swamp the coordinator's share this benchmark measures.
gonio::proto::SamplingPlan PlanFor(int n) {
  const int nphi = n >= 1000 ? 100 : 10;
  const int ntheta = (n + nphi - 1) / nphi;
  gonio::proto::SamplingPlan plan;
  for (int i = 0; i < ntheta; ++i) plan.add_theta_deg(60.0 * i / ntheta);
  for (int j = 0; j < nphi; ++j) plan.add_phi_deg(360.0 * j / nphi);
  plan.set_rays(10);
  return plan;
}

struct Figure {
  int tasks = 0;
  double wall_ms_per_task = 0, cpu_ms_per_task = 0;
};

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  std::vector<int> sizes;
  for (int i = 1; i < argc; ++i) sizes.push_back(std::atoi(argv[i]));
  if (sizes.empty()) sizes = {1000, 10000};
  absl::StatusOr<gonio::proto::Material> material = gonio::client::LoadPreset("thin-film-310.5");
  if (!material.ok()) {
    std::fprintf(stderr, "%s\n", material.status().ToString().c_str());
    return 1;
  }
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("coordinator-cost-" + std::to_string(getpid()) + ".db"))
                              .string();
  std::vector<Figure> figures;
  for (int n : sizes) {
    const gonio::proto::SamplingPlan plan = PlanFor(n);
    const int tasks = plan.theta_deg_size() * plan.phi_deg_size();
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = CpuSeconds();
    absl::StatusOr<gonio::client::EmbeddedResult> r =
        gonio::client::RunEmbedded(*material, plan, out, 1, nullptr);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = CpuSeconds() - c0;
    std::filesystem::remove(out);
    if (!r.ok()) {
      std::fprintf(stderr, "%d tasks: %s\n", tasks, r.status().ToString().c_str());
      return 1;
    }
    Figure f{tasks, 1000 * wall / tasks, 1000 * cpu / tasks};
    std::printf("%6d tasks: %8.2f s wall, %8.2f s CPU, %.3f ms wall/task, %.3f ms CPU/task\n",
                tasks, wall, cpu, f.wall_ms_per_task, f.cpu_ms_per_task);
    std::fflush(stdout);
    figures.push_back(f);
  }
  if (figures.size() >= 2) {
    const Figure& a = figures.front();
    const Figure& b = figures.back();
    std::printf("cost per task, %d vs %d tasks: wall ratio %.3f, CPU ratio %.3f (flat: <= 1.2)\n",
                b.tasks, a.tasks, b.wall_ms_per_task / a.wall_ms_per_task,
                b.cpu_ms_per_task / a.cpu_ms_per_task);
  }
  return 0;
}
