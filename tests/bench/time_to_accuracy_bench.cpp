// Time to accuracy (issue 9): a full isotropic BRDF (theta 0..85 step 5, 20 bins, 2 threads) of
// paint-rough-3 and of pearl, today's tracer (as the issue was filed: 8 splits, 1 at platelets,
// no surface splits -- `--branching split`) beside the faster one, in one run. The new tree, the
// default since, is plan.scatter_splits 0 (no deterministic splits inside the paint: one path per
// ray, by power-proportional roulette), plan.surface_splits (but every event met from the ambient
// still splits, so the specular lobe is not left to roulette) and plan.platelet_splits 0, with
// platelet face hits in closed form; today's pearl traces them as ray trees (plan.platelet_trees,
// the tracer when the issue was filed; the paint has no platelets). Prints per method the wall time
// (median of its runs), the rays and the RMS BRDF error, and the speed-up at equal error. Default
// rays: paint-rough-3 10^5 today (the yardstick) against 2 x 10^5 new; pearl 2000 for both
// (today's 10^4 would cost ~10 min a run here).
//
// The error needs no reference database (a 10^7-ray one costs hours here). Runs of one method
// with independent seeds A and B are independent draws of the same estimator, so per query
// value E|A - B|^2 = 2 Var(A): the sample variance over K runs estimates one run's variance.
// That is the whole error when the estimator is unbiased. Both methods are: splitting and
// power-proportional Russian roulette are each exact in expectation (section 2, "below that,
// choose one branch"), and so is any mix of the two. What is not unbiased is the capture tree:
// a cell reports its mean over its solid angle, and a tree with other cells has another
// expectation. So the bench also checks the two methods' means against each other, on the power
// that separate bias runs with uniform capture trees put in coarse regions of directions
// (BiasRatio says why): with d = mean_new - mean_today per region and bin, E d^2 = Var_new /
// K_new + Var_today / K_today when their expectations agree, and the ratio of the two sides
// (summed over regions, relative per bin) must stay below --max-bias-ratio (1 is no bias).
// The error estimate is itself noisy: where one run's tree splits a cell and another's does not,
// the point values differ by the cell's structure, so a few values carry much of the sum. Runs
// of today's tracer at theta 85 (10^5 rays) gave 0.195 from seeds 1000-1001 and 0.283 from
// seeds 2000-2002; hence three runs a method by default, and more rays for the new one.
// The geometry is built once per material (TraceTask keeps it), so only the first run pays it.
//
// The BRDFs are compared as storage::BrdfQuery evaluates them (its point values, 3.4) at a
// fixed set of directions, since the two methods' capture trees differ: at every sampled theta_i,
// theta_o 2.5..87.5 step 5 and phi_o 0..345 step 15 (7776 directions x 20 bins). The error is,
// per bin, the RMS over those values of one run's error divided by their mean, then RMS over
// the bins. The values are f cos(theta_o), what a renderer reads, not f: a cell's f is its power
// over its projected solid angle, so its noise grows as 1 / cos(theta_o) towards the horizon,
// and an RMS of f is then set by the few values nearest it (issue 11 found the RMS of f over
// the hemisphere has no finite value at all); the first trial of this bench saw two seeds of
// one method disagree by a factor 1.7 on it. The time is TraceTask's (tracing and the capture
// tree); merging and indexing for the comparison are not timed.
//
// Exits 1 when a target is missed: paint-rough-3 new error <= today's and median wall below
// --max-paint-seconds (60); pearl speed-up at equal error >= --min-pearl-speedup (5), with
// speed-up at equal error = (wall_today / wall_new) (err_today / err_new)^2 (Monte Carlo error
// falls as 1 / sqrt(time)); and the bias ratio below --max-bias-ratio (1.5) for both.
//
//   time_to_accuracy_bench [--only NAME] [--runs-today K] [--runs-new K] [--bias-runs K]
//     [--paint-today-rays N] [--paint-new-rays N] [--pearl-today-rays N] [--pearl-new-rays N]
//     [--new-splits S] [--new-surface 0|1] [--new-platelet-splits S] [--today-platelet-trees 0|1]
//     [--thetas "30 60"]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/tracer.h"

namespace gonio {
namespace {

constexpr int kBins = 20;
// BiasRatio's regions per incident direction, in the capture trees' frame (the mirror direction
// at +z): reflected or transmitted, by bands of 15 degrees from +z and sectors of 45 about it.
constexpr size_t kRegions = 2 * 12 * 8;
constexpr int kBiasLevel = 4;  // the bias runs' uniform trees: cells of about 8 degrees

size_t RegionOf(const proto::CellRecord& r) {
  const Vec3 c = storage::CellCenter(r.key());
  const double pi = 3.14159265358979323846;
  const double polar = std::acos(std::clamp(c.z, -1.0, 1.0)), azimuth = std::atan2(c.y, c.x) + pi;
  const size_t band = std::min<size_t>(11, static_cast<size_t>(polar / (pi / 12)));
  const size_t sector = std::min<size_t>(7, static_cast<size_t>(azimuth / (pi / 4)));
  return (r.transmitted() ? 96 : 0) + band * 8 + sector;
}

struct Method {
  std::string name;
  uint64_t rays = 0;
  std::optional<uint32_t> splits;  // unset: the tracer's default
  bool surface = false;
  std::optional<uint32_t> platelet_splits;  // unset: the tracer's default
  bool platelet_trees = false;              // plan.platelet_trees: today's platelet hits
  int uniform_level = 0;  // > 0: a uniform capture tree of this level, for BiasRatio only
};

struct Run {
  double wall = 0, cpu = 0;
  std::vector<double> f;  // query values f cos(theta_o): direction-major, kBins each
  std::vector<double> g;  // the capture trees' power per region (BiasRatio), kBins each
};

struct Summary {
  double wall = 0, cpu = 0;      // medians
  double error = 0;              // relative RMS error of one run
  double worst_bin = 0;          // the largest per-bin relative error
  std::vector<double> mean;      // per query value, over the runs
  std::vector<double> var;       // per query value: one run's variance (sample variance)
  std::vector<double> bin_mean;  // the mean BRDF per bin
  // The same over regions (BiasRatio).
  std::vector<double> region_mean, region_var;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

proto::SamplingPlan PlanFor(const Method& m, uint64_t seed, const std::vector<double>& thetas) {
  proto::SamplingPlan p;
  for (double t : thetas) p.add_theta_deg(t);
  p.set_rays(m.rays);
  p.set_wavelengths(kBins);
  p.set_seed(seed);
  if (m.splits) p.set_scatter_splits(*m.splits);
  p.set_surface_splits(m.surface);
  if (m.platelet_splits) p.set_platelet_splits(*m.platelet_splits);
  p.set_platelet_trees(m.platelet_trees);
  if (m.uniform_level > 0) {  // sampling.proto: no significance test, a tiny tolerance
    p.set_subdivision_significance(1);
    p.set_subdivision_tolerance(1e-30);
    p.set_min_rays_per_cell(1);
    p.set_max_level(static_cast<uint32_t>(m.uniform_level));
  }
  return proto::WithDefaults(p);
}

// The fixed query directions: theta_o 2.5..87.5 step 5, phi_o 0..345 step 15, reflected.
std::vector<Vec3> QueryDirections() {
  std::vector<Vec3> out;
  for (double t = 2.5; t < 90; t += 5) {
    for (double f = 0; f < 360; f += 15) out.push_back(DirectionFromAngles(t, f));
  }
  return out;
}

Run TraceRun(const proto::Material& material, const Method& m, uint64_t seed,
             const std::vector<double>& thetas) {
  const proto::SamplingPlan plan = PlanFor(m, seed, thetas);
  worker::TraceOptions opts;
  opts.threads = 2;
  std::vector<proto::CaptureTree> trees;
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  Run run;
  const auto start = std::chrono::steady_clock::now();
  const double cpu0 = CpuSeconds();
  for (uint32_t i = 0; i < dirs.size(); ++i) {
    absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(material, plan, i, dirs[i], opts);
    if (!t.ok()) {
      std::fprintf(stderr, "trace: %s\n", t.status().ToString().c_str());
      std::exit(2);
    }
    trees.push_back(*std::move(t));
  }
  run.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.cpu = CpuSeconds() - cpu0;
  run.g.assign(dirs.size() * kRegions * kBins, 0.0);
  for (size_t i = 0; i < trees.size(); ++i) {
    for (const proto::CellRecord& r : trees[i].records()) {
      double* to = &run.g[(i * kRegions + RegionOf(r)) * kBins];
      for (int b = 0; b < kBins && b < r.ratio_size(); ++b) to[b] += r.ratio(b);
    }
  }
  if (m.uniform_level > 0) return run;  // for BiasRatio: no query values
  absl::StatusOr<proto::BrdfSphere> sphere =
      storage::MergeCaptureTrees(material, plan, std::move(trees));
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
  const std::vector<Vec3> outs = QueryDirections();
  run.f.assign(thetas.size() * outs.size() * kBins, 0.0);
  for (size_t i = 0; i < thetas.size(); ++i) {
    proto::Direction in;
    in.set_theta_deg(thetas[i]);
    in.set_phi_deg(0);
    for (size_t o = 0; o < outs.size(); ++o) {
      double* v = &run.f[(i * outs.size() + o) * kBins];
      if (absl::Status s = (*q)->Evaluate(in, outs[o], v); !s.ok()) {
        std::fprintf(stderr, "evaluate: %s\n", s.ToString().c_str());
        std::exit(2);
      }
      for (int b = 0; b < kBins; ++b) v[b] *= outs[o].z;  // f cos(theta_o): see the top
    }
  }
  return run;
}

// Per value of the runs' `field`: the mean over the runs and one run's sample variance (for K = 2
// runs: (A - B)^2 / 2).
void MeanAndVariance(const std::vector<Run>& runs, std::vector<double> Run::*field,
                     std::vector<double>* mean, std::vector<double>* var) {
  const size_t k = runs.size(), n = (runs[0].*field).size();
  mean->assign(n, 0.0);
  var->assign(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    double sum = 0;
    for (const Run& r : runs) sum += (r.*field)[i];
    const double m = sum / k;
    double ss = 0;
    for (const Run& r : runs) ss += ((r.*field)[i] - m) * ((r.*field)[i] - m);
    (*mean)[i] = m;
    (*var)[i] = k > 1 ? ss / (k - 1) : 0.0;
  }
}

Summary Summarise(const std::vector<Run>& runs) {
  Summary s;
  MeanAndVariance(runs, &Run::g, &s.region_mean, &s.region_var);
  if (runs[0].f.empty()) return s;  // bias runs
  std::vector<double> walls, cpus;
  for (const Run& r : runs) {
    walls.push_back(r.wall);
    cpus.push_back(r.cpu);
  }
  s.wall = Median(walls);
  s.cpu = Median(cpus);
  MeanAndVariance(runs, &Run::f, &s.mean, &s.var);
  const size_t n = s.mean.size();
  s.bin_mean.assign(kBins, 0.0);
  std::vector<double> bin_var(kBins, 0.0);
  const size_t values = n / kBins;
  for (size_t i = 0; i < n; ++i) {
    s.bin_mean[i % kBins] += s.mean[i] / values;
    bin_var[i % kBins] += s.var[i] / values;
  }
  double sum = 0;
  for (int b = 0; b < kBins; ++b) {
    const double rel = std::sqrt(bin_var[b]) / s.bin_mean[b];
    s.worst_bin = std::max(s.worst_bin, rel);
    sum += rel * rel;
  }
  s.error = std::sqrt(sum / kBins);
  return s;
}

// sum_i d_i^2 / sum_i (Var_new / K_new + Var_today / K_today) over the power the methods' bias
// runs put in coarse regions of directions, each divided by its bin's total squared: about 1 when
// the two methods have the same expectation. Not on the point values the error is taken on: a
// point value is its cell's mean, so runs whose adaptive trees split differently have different
// expectations there -- next to the flat top's specular peak above all, whose neighbours' values
// follow the peak cell's size -- and that made the ratio of two identical methods (seeds 1000..
// against 2000.., 8 runs each) 1.47. Summing the adaptive trees' records by region gave 0.98
// there, but pearl's today and new then differed at 3.9: a method of other noise has other
// cells, and a cell of 20-30 degrees that straddles a region's border moves all its power across
// it (with uniform level-4 trees the same pair gave 1.08, level 3 and 20 times the rays 1.3).
// Hence separate bias runs of both methods on uniform trees (Method::uniform_level), the same
// cells every run.
double BiasRatio(const Summary& today, size_t k_today, const Summary& fresh, size_t k_new) {
  std::vector<double> bin(kBins, 0.0);
  for (size_t i = 0; i < today.region_mean.size(); ++i) {
    bin[i % kBins] += today.region_mean[i] + fresh.region_mean[i];
  }
  double num = 0, den = 0;
  for (size_t i = 0; i < today.region_mean.size(); ++i) {
    const double m = bin[i % kBins];
    const double d = fresh.region_mean[i] - today.region_mean[i];
    num += d * d / (m * m);
    den += (fresh.region_var[i] / k_new + today.region_var[i] / k_today) / (m * m);
  }
  return num / den;
}

struct Options {
  std::string only;
  int runs_today = 3, runs_new = 3;
  int bias_runs = 3;  // per method; below 2 skips the bias check
  uint64_t paint_today = 100000, paint_new = 200000, pearl_today = 2000, pearl_new = 2000;
  std::optional<uint32_t> new_splits = 0;
  bool new_surface = true;
  std::optional<uint32_t> new_platelet_splits = 0;
  bool today_platelet_trees = true;  // 0: today's splits with closed-form platelet hits
  std::vector<double> thetas;
  double max_paint_seconds = 60, min_pearl_speedup = 5, max_bias = 1.5;
};

bool Bench(const std::string& name, const Method& today, const Method& fresh, const Options& o) {
  absl::StatusOr<proto::Material> material = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/" + name + ".textproto");
  if (!material.ok()) {
    std::fprintf(stderr, "%s\n", material.status().ToString().c_str());
    std::exit(2);
  }
  std::printf("\n%s: %zu incident directions, %d bins, 2 threads\n", name.c_str(), o.thetas.size(),
              kBins);
  std::vector<Run> a, b;
  // Interleaved, so a change of load on the machine falls on both methods alike.
  for (int i = 0; i < std::max(o.runs_today, o.runs_new); ++i) {
    if (i < o.runs_today) {
      a.push_back(TraceRun(*material, today, 1000 + i, o.thetas));
      std::printf("  %-6s run %d: %.1f s wall, %.1f s CPU\n", today.name.c_str(), i + 1,
                  a.back().wall, a.back().cpu);
      std::fflush(stdout);
    }
    if (i < o.runs_new) {
      b.push_back(TraceRun(*material, fresh, 2000 + i, o.thetas));
      std::printf("  %-6s run %d: %.1f s wall, %.1f s CPU\n", fresh.name.c_str(), i + 1,
                  b.back().wall, b.back().cpu);
      std::fflush(stdout);
    }
  }
  // BiasRatio's runs: uniform trees, interleaved too.
  std::vector<Run> ua, ub;
  Method bias_today = today, bias_new = fresh;
  bias_today.uniform_level = bias_new.uniform_level = kBiasLevel;
  for (int i = 0; i < o.bias_runs; ++i) {
    ua.push_back(TraceRun(*material, bias_today, 3000 + i, o.thetas));
    ub.push_back(TraceRun(*material, bias_new, 4000 + i, o.thetas));
    std::printf("  bias run %d (uniform level-%d trees): today %.1f s, new %.1f s wall\n", i + 1,
                kBiasLevel, ua.back().wall, ub.back().wall);
    std::fflush(stdout);
  }
  const Summary st = Summarise(a), sn = Summarise(b);
  const uint64_t dirs = o.thetas.size();
  auto print = [&](const Method& m, const Summary& s, size_t k) {
    std::printf(
        "  %-6s splits %s%s%s%s: %llu rays (%llu per direction), median wall %.1f s (CPU %.1f s) "
        "over %zu runs, RMS BRDF error %.4f of the mean (worst bin %.4f)\n",
        m.name.c_str(), m.splits ? std::to_string(*m.splits).c_str() : "default",
        m.surface ? " + surface" : "",
        m.platelet_splits ? (", platelet " + std::to_string(*m.platelet_splits)).c_str() : "",
        m.platelet_trees ? ", platelet trees" : "", static_cast<unsigned long long>(m.rays * dirs),
        static_cast<unsigned long long>(m.rays), s.wall, s.cpu, k, s.error, s.worst_bin);
  };
  print(today, st, a.size());
  print(fresh, sn, b.size());
  const double bias =
      o.bias_runs >= 2 ? BiasRatio(Summarise(ua), ua.size(), Summarise(ub), ub.size()) : 0.0;
  const double speedup = st.wall / sn.wall;
  const double equal = speedup * (st.error / sn.error) * (st.error / sn.error);
  std::printf(
      "  wall ratio today/new %.2fx; error ratio new/today %.3f; speed-up at equal error %.2fx; "
      "bias ratio %.3f (1 = none; target < %.2f)\n",
      speedup, sn.error / st.error, equal, bias, o.max_bias);
  if (o.bias_runs < 2) std::printf("  bias: not checked (--bias-runs below 2)\n");
  bool pass = bias < o.max_bias;
  if (name == "paint-rough-3") {
    const bool ok = sn.error <= st.error && sn.wall < o.max_paint_seconds;
    std::printf("  target: new error <= today's and median wall < %.0f s: %s\n",
                o.max_paint_seconds, ok ? "met" : "NOT met");
    pass &= ok;
  } else {
    const bool ok = equal >= o.min_pearl_speedup;
    std::printf("  target: speed-up at equal error >= %.1fx: %s\n", o.min_pearl_speedup,
                ok ? "met" : "NOT met");
    pass &= ok;
  }
  return pass;
}

}  // namespace
}  // namespace gonio

int main(int argc, char** argv) {
  using namespace gonio;
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--only") o.only = v;
    if (k == "--runs-today") o.runs_today = std::atoi(v);
    if (k == "--runs-new") o.runs_new = std::atoi(v);
    if (k == "--bias-runs") o.bias_runs = std::atoi(v);
    if (k == "--paint-today-rays") o.paint_today = std::strtoull(v, nullptr, 10);
    if (k == "--paint-new-rays") o.paint_new = std::strtoull(v, nullptr, 10);
    if (k == "--pearl-today-rays") o.pearl_today = std::strtoull(v, nullptr, 10);
    if (k == "--pearl-new-rays") o.pearl_new = std::strtoull(v, nullptr, 10);
    if (k == "--new-splits") o.new_splits = static_cast<uint32_t>(std::atoi(v));
    if (k == "--new-surface") o.new_surface = std::atoi(v) != 0;
    if (k == "--new-platelet-splits") o.new_platelet_splits = static_cast<uint32_t>(std::atoi(v));
    if (k == "--today-platelet-trees") o.today_platelet_trees = std::atoi(v) != 0;
    if (k == "--max-paint-seconds") o.max_paint_seconds = std::atof(v);
    if (k == "--min-pearl-speedup") o.min_pearl_speedup = std::atof(v);
    if (k == "--max-bias-ratio") o.max_bias = std::atof(v);
    if (k == "--thetas") {
      std::istringstream in(v);
      for (double t; in >> t;) o.thetas.push_back(t);
    }
  }
  if (o.runs_today < 2 || o.runs_new < 2) {
    std::fprintf(stderr, "need at least 2 runs per method (the error is their spread)\n");
    return 2;
  }
  if (o.thetas.empty()) {
    for (int t = 0; t <= 85; t += 5) o.thetas.push_back(t);
  }
  bool pass = true;
  if (o.only.empty() || o.only == "paint-rough-3") {
    pass &= Bench("paint-rough-3", {"today", o.paint_today, 8u, false, 1u},
                  {"new", o.paint_new, o.new_splits, o.new_surface, o.new_platelet_splits}, o);
  }
  if (o.only.empty() || o.only == "pearl") {
    pass &= Bench("pearl", {"today", o.pearl_today, 8u, false, 1u, o.today_platelet_trees},
                  {"new", o.pearl_new, o.new_splits, o.new_surface, o.new_platelet_splits}, o);
  }
  std::printf("\n%s\n", pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}
