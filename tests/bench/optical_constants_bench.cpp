// Real optical constants (issue 28): what per-bin optics cost per ray. pearl-rutile (the Fig. 13
// pearl with rutile and mica tables, its platelet films prepared per bin) against pearl (constant
// indices), and metallic-silver (aluminium flakes, complex Fresnel per bin) beside them; the
// target is the "pearl-rutile within 3x pearl per ray". CPU seconds of one thread, medians
// of --repeats interleaved runs (the machine is shared). Exits 1 when the target is missed.
//
//   optical_constants_bench [--rays N] [--repeats K] [--max-ratio R]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "gonio/client/presets.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

gonio::proto::Material Load(const char* name) {
  absl::StatusOr<gonio::proto::Material> m = gonio::client::LoadPreset(name);
  if (!m.ok()) {
    std::fprintf(stderr, "%s: %s\n", name, std::string(m.status().message()).c_str());
    std::exit(2);
  }
  return *m;
}

// CPU seconds per ray of task 0 at theta `theta`, one thread.
double PerRay(const gonio::proto::Material& m, double theta, uint64_t rays) {
  gonio::proto::SamplingPlan plan;
  plan.add_theta_deg(theta);
  plan.set_rays(rays);
  plan = gonio::proto::WithDefaults(plan);
  gonio::proto::Direction in;
  in.set_theta_deg(theta);
  gonio::worker::TraceOptions opts;
  opts.threads = 1;
  const double cpu0 = CpuSeconds();
  absl::StatusOr<gonio::proto::CaptureTree> t = gonio::worker::TraceTask(m, plan, 0, in, opts);
  const double cpu = CpuSeconds() - cpu0;
  if (!t.ok()) {
    std::fprintf(stderr, "trace failed: %s\n", std::string(t.status().message()).c_str());
    std::exit(2);
  }
  return cpu / double(rays);
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t rays = 2000;
  int repeats = 5;
  double max_ratio = 3.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--rays")) rays = std::strtoull(argv[i + 1], nullptr, 10);
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--max-ratio")) max_ratio = std::atof(argv[i + 1]);
  }
  const gonio::proto::Material pearl = Load("pearl"), rutile = Load("pearl-rutile"),
                               silver = Load("metallic-silver");
  PerRay(pearl, 0, rays / 4);  // warm the geometry cache and the allocator
  std::vector<double> a, b, c;
  for (int k = 0; k < repeats; ++k) {
    a.push_back(PerRay(pearl, 0, rays));
    b.push_back(PerRay(rutile, 0, rays));
    c.push_back(PerRay(silver, 45, rays));
  }
  const double ratio = Median(b) / Median(a);
  std::printf("%llu rays, one thread, medians of %d (CPU us per ray):\n",
              static_cast<unsigned long long>(rays), repeats);
  std::printf("  pearl            %8.2f\n", 1e6 * Median(a));
  std::printf("  pearl-rutile     %8.2f   ratio to pearl %.2f (target <= %.1f)\n", 1e6 * Median(b),
              ratio, max_ratio);
  std::printf("  metallic-silver  %8.2f   at 45 deg\n", 1e6 * Median(c));
  if (!(ratio <= max_ratio)) {
    std::printf("FAILED: pearl-rutile costs %.2fx pearl per ray\n", ratio);
    return 1;
  }
  return 0;
}
