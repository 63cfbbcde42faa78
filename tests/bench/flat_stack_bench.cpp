// Flat stacks (issue 9 item 5): a thin film's default task (theta 0, 10^4 rays, 20 bins) traced ray
// by ray (TraceOptions::reuse_flat_trees = false, the tracer's method before the reuse) and with
// one tree reused for every ray, side by side in one run; and the cost of the same film at
// theta 89 against theta 30 (10 azimuths, as issue 9 measured it). Medians of --repeats runs.
// Exits 1 when a target is missed: reuse at least --min-speedup x faster (50) with the same
// energies within 1e-12, and theta 89 at most --max-grazing x theta 30 (10).
//
//   flat_stack_bench [--repeats K] [--min-speedup S] [--max-grazing G]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"

namespace {

using gonio::proto::CaptureTree;

// thin-film-310.5 (client/presets): index 2.3, optical thickness 310.5 nm, in air over black.
gonio::proto::Material Film() {
  gonio::proto::Material m;
  gonio::proto::Layer* l = m.add_layers();
  l->set_index(2.3);
  l->set_optical_thickness_nm(310.5);
  m.mutable_backing()->set_kind(gonio::proto::Backing::BLACK);
  return m;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Cost {
  double wall = 0, cpu = 0;
};
double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

// Wall and process CPU seconds to trace every direction of `plan` (one task each) with 2 threads.
Cost TimePlan(const gonio::proto::Material& m, const gonio::proto::SamplingPlan& plan_in,
              bool reuse, CaptureTree* first) {
  const gonio::proto::SamplingPlan plan = gonio::proto::WithDefaults(plan_in);
  gonio::worker::TraceOptions opts;
  opts.threads = 2;
  opts.reuse_flat_trees = reuse;
  const auto start = std::chrono::steady_clock::now();
  const double cpu0 = CpuSeconds();
  uint32_t task = 0;
  for (const gonio::proto::Direction& d : gonio::proto::IncidentDirections(plan)) {
    absl::StatusOr<CaptureTree> t = gonio::worker::TraceTask(m, plan, task, d, opts);
    if (!t.ok()) {
      std::fprintf(stderr, "trace failed: %s\n", std::string(t.status().message()).c_str());
      std::exit(2);
    }
    if (task++ == 0 && first) *first = *t;
  }
  return {std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
          CpuSeconds() - cpu0};
}

double MedianWall(const std::vector<Cost>& v) {
  std::vector<double> w;
  for (const Cost& c : v) w.push_back(c.wall);
  return Median(w);
}
double MedianCpu(const std::vector<Cost>& v) {
  std::vector<double> w;
  for (const Cost& c : v) w.push_back(c.cpu);
  return Median(w);
}

}  // namespace

int main(int argc, char** argv) {
  long repeats = 3, profile = 0, profile_grazing = 0;
  double min_speedup = 50.0, max_grazing = 10.0;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--repeats") && has_value) {
      repeats = std::max(1L, std::atol(argv[++i]));
    } else if (!std::strcmp(argv[i], "--profile-reuse") && has_value) {
      profile = std::atol(argv[++i]);  // only the reused default task, this many times
    } else if (!std::strcmp(argv[i], "--profile-grazing") && has_value) {
      profile_grazing = std::atol(argv[++i]);  // only theta 89, 10 rays x 10 azimuths
    } else if (!std::strcmp(argv[i], "--min-speedup") && has_value) {
      min_speedup = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--max-grazing") && has_value) {
      max_grazing = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--repeats K] [--min-speedup S] [--max-grazing G]\n",
                   argv[0]);
      return 2;
    }
  }
  const gonio::proto::Material film = Film();
  bool ok = true;
  if (profile > 0) {
    for (long r = 0; r < profile; ++r) TimePlan(film, gonio::proto::SamplingPlan(), true, nullptr);
    return 0;
  }
  if (profile_grazing > 0) {
    gonio::proto::SamplingPlan p89;
    p89.set_rays(10);
    for (int k = 0; k < 10; ++k) p89.add_phi_deg(36.0 * k);
    p89.add_theta_deg(89);
    for (long r = 0; r < profile_grazing; ++r) TimePlan(film, p89, true, nullptr);
    return 0;
  }

  // The default `gonio run` plan: theta 0, 10^4 rays, 20 bins.
  gonio::proto::SamplingPlan def;
  std::vector<Cost> every, once;
  CaptureTree a, b;
  for (long r = 0; r < repeats; ++r) {
    every.push_back(TimePlan(film, def, false, &a));
    once.push_back(TimePlan(film, def, true, &b));
  }
  double diff = 0.0;
  for (int k = 0; k < a.energy().reflected_size(); ++k) {
    diff = std::max(diff, std::abs(a.energy().reflected(k) - b.energy().reflected(k)));
    diff = std::max(diff, std::abs(a.energy().absorbed(k) - b.energy().absorbed(k)));
  }
  // The target is checked on CPU time: on a shared machine the wall time of a task of a few ms
  // is mostly waiting for a core. Both are printed.
  const double speedup = MedianCpu(every) / MedianCpu(once);
  std::printf(
      "thin-film-310.5 default task (theta 0, 10^4 rays), medians of %ld: every ray "
      "traced %.3f s wall %.3f s CPU, one tree reused %.4f s wall %.4f s CPU: %.0fx less "
      "CPU (target >= %.0fx), %.0fx less wall; max |dE| %.2g (target <= 1e-12)\n",
      repeats, MedianWall(every), MedianCpu(every), MedianWall(once), MedianCpu(once), speedup,
      min_speedup, MedianWall(every) / MedianWall(once), diff);
  ok &= speedup >= min_speedup && diff <= 1e-12;

  // Grazing: 10 rays at 10 azimuths, theta 30 against 89; and the default 10^4 rays.
  for (uint64_t rays : {10ULL, 10000ULL}) {
    gonio::proto::SamplingPlan p30, p89;
    for (auto* p : {&p30, &p89}) {
      p->set_rays(rays);
      for (int k = 0; k < 10; ++k) p->add_phi_deg(36.0 * k);
    }
    p30.add_theta_deg(30);
    p89.add_theta_deg(89);
    std::vector<Cost> t30, t89;
    for (long r = 0; r < repeats; ++r) {
      t30.push_back(TimePlan(film, p30, true, nullptr));
      t89.push_back(TimePlan(film, p89, true, nullptr));
    }
    const double ratio = MedianCpu(t89) / MedianCpu(t30);
    std::printf(
        "thin-film-310.5, %llu rays x 10 azimuths: theta 30 %.4f s wall %.4f s CPU, "
        "theta 89 %.4f s wall %.4f s CPU: CPU ratio %.2f (target <= %.0f)\n",
        static_cast<unsigned long long>(rays), MedianWall(t30), MedianCpu(t30), MedianWall(t89),
        MedianCpu(t89), ratio, max_grazing);
    ok &= ratio <= max_grazing;
  }
  std::printf("%s\n", ok ? "PASS" : "FAIL: a target was missed");
  return ok ? 0 : 1;
}
