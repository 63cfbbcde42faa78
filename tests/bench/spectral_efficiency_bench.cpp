// Per-bin efficiency of the ray tree (issue 31 item 1): one incident direction, K seeds per
// method, one thread; per wavelength bin the variance of one run times its CPU time, for the
// default tree and the tree before issue 31 (plan.spectral_splits 0, "sp0") beside the split
// tree (`gonio run --branching split`: 8 splits inside the paint, 1 at platelets, no surface
// splits), and any other method named on the command line.
//
// Monte Carlo efficiency is 1 / (variance x cost): a method's per-bin "variance x CPU" is the CPU
// time it needs to reach a given relative variance in that bin, so the ratio of two methods' is
// how much longer one takes than the other to reach the same error there. A path carries every
// bin at once, and power-proportional roulette picks one child for all of them together, with
// wavelength-independent Fresnel powers: right for the bins a pigment spares, but in the bins it
// absorbs nearly all the light that comes back out went by the weak reflection off a sphere,
// which roulette follows in a few % of the rays at the parent's whole power (worker/ray_tree.h
// kSpectralSplits). Before issue 31 that left paint-rough-3's 550-770 nm albedo at 1.7-1.9x
// split's variance x CPU while its pass band was at 0.3-0.5x.
//
// Three variances per bin, each relative (over the square of its mean):
//  - brdf: runs with independent seeds are independent draws of one estimator, so per query
//    value their sample variance estimates one run's (as in time_to_accuracy_bench). The values
//    are storage::BrdfQuery's f cos(theta_o) (what a renderer reads, see there) at theta_o
//    2.5..87.5 step 5 and phi_o 0..345 step 15, reflected; their mean variance over their mean^2.
//    The rough top's white specular lobe dominates it.
//  - records: the capture's own error estimate of the albedo, the sum of the reflected records'
//    variances (each from the rays' spread within the run, storage/capture_tree.cpp), averaged
//    over the runs: what `--target-error` reads, and the diffuse light's noise, lobe or not.
//  - albedo: the ledger's reflected power per run, across the seeds. One number a run: with K = 6
//    its variance is itself uncertain by a factor ~2 either way (F(5, 5)), so it is printed as a
//    check on records, not a target.
// CPU is std::clock over TraceTask (tracing and the capture tree), the median over the runs;
// the geometry is built before the first run. Methods are run interleaved, seed by seed, so a
// change of load falls on all of them alike.
//
// Exits 1 when the default tree's brdf or records variance x CPU exceeds --max-ratio (1.5) times
// split's in any bin of any preset.
//
//   spectral_efficiency_bench [--presets a,b,...] [--theta T] [--rays N] [--seeds K]
//     [--methods sp0,default,...] [--max-ratio R]
//
// Methods: split (the reference, always run), default (the plan's defaults), sN (the default tree
// with N scatter splits), spN (the default tree with N spectral splits; sp0 is the tree before
// issue 31).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/query.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/tracer.h"

namespace gonio {
namespace {

constexpr int kBins = 20;

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// A method: what it sets on the plan.
using PlanEdit = std::function<void(proto::SamplingPlan*)>;
const std::map<std::string, PlanEdit>& Methods() {
  static const auto* m = new std::map<std::string, PlanEdit>{
      {"split",
       [](proto::SamplingPlan* p) {  // client/cli/sampling_flags.cpp, --branching split
         p->set_scatter_splits(8);
         p->set_surface_splits(false);
         p->set_platelet_splits(1);
       }},
      {"default", [](proto::SamplingPlan*) {}},
  };
  return *m;
}

// A method by name: one of Methods(); "sN", the default tree with N scatter splits; "spN", the
// default tree with N spectral splits ("sp0": the default tree before issue 31).
PlanEdit MethodNamed(const std::string& name) {
  if (Methods().count(name)) return Methods().at(name);
  if (name.size() > 2 && name.compare(0, 2, "sp") == 0) {
    const uint32_t n = static_cast<uint32_t>(std::atoi(name.c_str() + 2));
    return [n](proto::SamplingPlan* p) { p->set_spectral_splits(n); };
  }
  if (name.size() > 1 && name[0] == 's') {
    const uint32_t n = static_cast<uint32_t>(std::atoi(name.c_str() + 1));
    return [n](proto::SamplingPlan* p) { p->set_scatter_splits(n); };
  }
  return nullptr;
}

struct Run {
  double cpu = 0;
  std::vector<double> f;        // query values f cos(theta_o), direction-major, kBins each
  std::vector<double> albedo;   // the ledger's reflected power per bin
  std::vector<double> records;  // per bin, the sum of the reflected records' variances
  uint64_t segments = 0;
};

Run TraceRun(const proto::Material& material, const PlanEdit& edit, double theta, uint64_t rays,
             uint64_t seed) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(rays);
  p.set_wavelengths(kBins);
  p.set_seed(seed);
  edit(&p);
  const proto::SamplingPlan plan = proto::WithDefaults(p);
  worker::TraceOptions opts;
  opts.threads = 1;
  const proto::Direction in = proto::IncidentDirections(plan).at(0);
  Run run;
  const double cpu0 = CpuSeconds();
  absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(material, plan, 0, in, opts);
  run.cpu = CpuSeconds() - cpu0;
  if (!t.ok()) {
    std::fprintf(stderr, "trace: %s\n", t.status().ToString().c_str());
    std::exit(2);
  }
  run.segments = t->segments();
  run.albedo.assign(t->energy().reflected().begin(), t->energy().reflected().end());
  run.records.assign(kBins, 0.0);
  for (const proto::CellRecord& r : t->records()) {
    if (r.transmitted()) continue;
    for (int b = 0; b < kBins; ++b) run.records[b] += r.variance(b);
  }
  absl::StatusOr<proto::BrdfSphere> sphere = storage::MergeCaptureTrees(material, plan, {*t});
  if (!sphere.ok()) {
    std::fprintf(stderr, "merge: %s\n", sphere.status().ToString().c_str());
    std::exit(2);
  }
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(*std::move(sphere));
  if (!q.ok()) {
    std::fprintf(stderr, "query: %s\n", q.status().ToString().c_str());
    std::exit(2);
  }
  const Vec3 wi = DirectionFromAngles(theta, 0);
  double v[kBins];
  for (double to = 2.5; to < 90; to += 5) {
    for (double fo = 0; fo < 360; fo += 15) {
      const Vec3 wo = DirectionFromAngles(to, fo);
      if (absl::Status s = (*q)->Evaluate(wi, wo, v); !s.ok()) {
        std::fprintf(stderr, "evaluate: %s\n", s.ToString().c_str());
        std::exit(2);
      }
      for (int b = 0; b < kBins; ++b) run.f.push_back(v[b] * wo.z);
    }
  }
  return run;
}

struct Summary {
  double cpu = 0;  // median
  double segments = 0;
  std::vector<double> brdf, albedo;  // per bin: relative variance of one run
  std::vector<double> records;       // per bin: mean over runs of records / albedo^2
  std::vector<double> mean_albedo;
};

// Per value of `field`: the sample variance over the runs; per bin the mean of those over the
// square of the values' mean.
std::vector<double> RelativeVariance(const std::vector<Run>& runs,
                                     std::vector<double> Run::*field) {
  const size_t k = runs.size(), n = (runs[0].*field).size();
  std::vector<double> mean(kBins, 0.0), var(kBins, 0.0);
  for (size_t i = 0; i < n; ++i) {
    double sum = 0;
    for (const Run& r : runs) sum += (r.*field)[i];
    const double m = sum / k;
    double ss = 0;
    for (const Run& r : runs) ss += ((r.*field)[i] - m) * ((r.*field)[i] - m);
    mean[i % kBins] += m;
    var[i % kBins] += ss / (k - 1);
  }
  const double per_bin = static_cast<double>(n / kBins);
  std::vector<double> rel(kBins);
  for (int b = 0; b < kBins; ++b) {
    const double m = mean[b] / per_bin;
    rel[b] = m > 0 ? (var[b] / per_bin) / (m * m) : 0.0;
  }
  return rel;
}

Summary Summarise(const std::vector<Run>& runs) {
  Summary s;
  std::vector<double> cpus;
  for (const Run& r : runs) {
    cpus.push_back(r.cpu);
    s.segments += static_cast<double>(r.segments) / runs.size();
  }
  s.cpu = Median(cpus);
  s.brdf = RelativeVariance(runs, &Run::f);
  s.albedo = RelativeVariance(runs, &Run::albedo);
  s.mean_albedo.assign(kBins, 0.0);
  s.records.assign(kBins, 0.0);
  for (const Run& r : runs) {
    for (int b = 0; b < kBins; ++b) s.mean_albedo[b] += r.albedo[b] / runs.size();
  }
  for (const Run& r : runs) {
    for (int b = 0; b < kBins; ++b) {
      s.records[b] += r.records[b] / (s.mean_albedo[b] * s.mean_albedo[b]) / runs.size();
    }
  }
  return s;
}

struct Options {
  std::vector<std::string> presets = {"paint-rough-3", "pearl", "paint-particle-10"};
  std::vector<std::string> methods = {"sp0", "default"};
  double theta = 30;
  uint64_t rays = 20000;
  int seeds = 6;
  double max_ratio = 1.5;
};

// Prints the per-bin table of `preset` and returns the largest default/split brdf ratio.
double Bench(const std::string& preset, const Options& o) {
  absl::StatusOr<proto::Material> material = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/" + preset + ".textproto");
  if (!material.ok()) {
    std::fprintf(stderr, "%s\n", material.status().ToString().c_str());
    std::exit(2);
  }
  std::vector<std::string> names = {"split"};
  for (const std::string& m : o.methods) {
    if (m != "split") names.push_back(m);
  }
  // The geometry, once (TraceTask keeps it for the next task of the material).
  TraceRun(*material, Methods().at("split"), o.theta, 10, 1);
  std::vector<std::vector<Run>> runs(names.size());
  for (int i = 0; i < o.seeds; ++i) {  // interleaved, so a change of load falls on all alike
    for (size_t m = 0; m < names.size(); ++m) {
      runs[m].push_back(TraceRun(*material, MethodNamed(names[m]), o.theta, o.rays, 1000 + i));
    }
  }
  std::vector<Summary> s;
  for (const auto& r : runs) s.push_back(Summarise(r));
  std::printf("\n%s, theta %g, %llu rays, %d seeds per method, 1 thread\n", preset.c_str(), o.theta,
              static_cast<unsigned long long>(o.rays), o.seeds);
  for (size_t m = 0; m < names.size(); ++m) {
    std::printf("  %-10s median CPU %.3f s, %.1f segments per ray\n", names[m].c_str(), s[m].cpu,
                s[m].segments / o.rays);
  }
  std::printf(
      "  variance x CPU against split's, per bin: brdf (query values), records (the capture's "
      "own albedo error), albedo (across seeds)\n");
  std::printf("  %5s %8s", "nm", "albedo");
  for (size_t m = 1; m < names.size(); ++m) {
    std::printf(" %12s %8s %8s", (names[m] + ":brdf").c_str(), "records", "albedo");
  }
  std::printf("\n");
  double worst = 0;
  for (int b = 0; b < kBins; ++b) {
    const double nm = 380.0 + (b + 0.5) * 400.0 / kBins;
    std::printf("  %5.0f %8.4f", nm, s[0].mean_albedo[b]);
    for (size_t m = 1; m < names.size(); ++m) {
      const double rb = (s[m].brdf[b] * s[m].cpu) / (s[0].brdf[b] * s[0].cpu);
      const double ra = (s[m].albedo[b] * s[m].cpu) / (s[0].albedo[b] * s[0].cpu);
      const double rc = (s[m].records[b] * s[m].cpu) / (s[0].records[b] * s[0].cpu);
      std::printf(" %12.2f %8.2f %8.2f", rb, rc, ra);
      if (names[m] == "default") worst = std::max({worst, rb, rc});
    }
    std::printf("\n");
  }
  std::printf("  default: worst bin %.2fx split's (target <= %.2f): %s\n", worst, o.max_ratio,
              worst <= o.max_ratio ? "met" : "NOT met");
  std::fflush(stdout);
  return worst;
}

}  // namespace
}  // namespace gonio

int main(int argc, char** argv) {
  using namespace gonio;
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s: needs a value\n", k.c_str());
      return 2;
    }
    const char* v = argv[++i];
    if (k == "--presets") {
      o.presets = Split(v);
    } else if (k == "--methods") {
      o.methods = Split(v);
    } else if (k == "--theta") {
      o.theta = std::atof(v);
    } else if (k == "--rays") {
      o.rays = std::strtoull(v, nullptr, 10);
    } else if (k == "--seeds") {
      o.seeds = std::atoi(v);
    } else if (k == "--max-ratio") {
      o.max_ratio = std::atof(v);
    } else {
      std::fprintf(stderr,
                   "usage: %s [--presets a,b] [--theta T] [--rays N] [--seeds K] [--methods "
                   "default,...] [--max-ratio R]\n",
                   argv[0]);
      return 2;
    }
  }
  if (o.seeds < 2) {
    std::fprintf(stderr, "--seeds: at least 2 (the variance is their spread)\n");
    return 2;
  }
  for (const std::string& m : o.methods) {
    if (!MethodNamed(m)) {
      std::fprintf(stderr, "--methods: unknown method '%s'\n", m.c_str());
      return 2;
    }
  }
  if (std::find(o.methods.begin(), o.methods.end(), "default") == o.methods.end()) {
    o.methods.insert(o.methods.begin(), "default");
  }
  double worst = 0;
  for (const std::string& p : o.presets) worst = std::max(worst, Bench(p, o));
  const bool pass = worst <= o.max_ratio;
  std::printf("\nworst default/split bin over the presets: %.2fx (target <= %.2f)\n%s\n", worst,
              o.max_ratio, pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}
