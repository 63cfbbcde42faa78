// BrdfQuery throughput (issue 7): Evaluate, Sample and Pdf per second on one core, on a 20-bin
// paint database (paint-rough-1.5) sampled at all 18 incident thetas 0, 5, ..., 85, printed
// beside an analytic Walter-Beckmann evaluation (one wavelength) timed in the same run. The
// database is traced with few rays (the query cost depends on the records, not on their noise)
// and cached beside the binary. Rates are per second of the thread's CPU time, so a loaded
// machine does not understate them. Exits 1 when Evaluate misses its goal of 1 M/s per core.
//   cmake --build BUILD --target storage_query_bench && BUILD/bin/storage_query_bench [rays]
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "../storage/walter.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/worker/tracer.h"

namespace gonio {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// CPU time of the calling thread: the rate per core, whatever else the machine runs.
double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

absl::StatusOr<storage::BrdfDatabase> BuildOrLoad(const std::string& path, uint64_t rays) {
  if (std::filesystem::exists(path)) {
    absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
    if (db.ok() && db->plan.rays() == rays) return db;
  }
  absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/paint-rough-1.5.textproto");
  if (!m.ok()) return m.status();
  proto::SamplingPlan plan;
  for (int t = 0; t <= 85; t += 5) plan.add_theta_deg(t);
  plan.set_rays(rays);
  plan.set_wavelengths(20);
  plan = proto::WithDefaults(plan);
  std::vector<proto::CaptureTree> trees;
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  const auto t0 = std::chrono::steady_clock::now();
  for (uint32_t i = 0; i < dirs.size(); ++i) {
    absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(*m, plan, i, dirs[i]);
    if (!t.ok()) return t.status();
    trees.push_back(*std::move(t));
  }
  std::printf("traced %zu directions x %llu rays in %.1f s\n", dirs.size(),
              static_cast<unsigned long long>(rays), Seconds(t0));
  absl::StatusOr<proto::BrdfSphere> s = storage::MergeCaptureTrees(*m, plan, std::move(trees));
  if (!s.ok()) return s.status();
  storage::BrdfDatabase db{*m, plan, *std::move(s)};
  absl::Status w = storage::WriteBrdfDatabase(path, db);
  if (!w.ok()) return w;
  return storage::ReadBrdfDatabase(path);
}

int Main(int argc, char** argv) {
  const uint64_t rays = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 20000;
  const std::string path = std::string(GONIO_BENCH_DIR) + "/query_bench_paint.db";
  absl::StatusOr<storage::BrdfDatabase> db = BuildOrLoad(path, rays);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 2;
  }
  size_t records = 0;
  for (const proto::IncidentSample& s : db->sphere.incident()) records += s.records_size();
  auto t0 = std::chrono::steady_clock::now();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  if (!q.ok()) {
    std::fprintf(stderr, "%s\n", q.status().ToString().c_str());
    return 2;
  }
  std::printf("%s: %d incident directions, %zu records, %d bins; index built in %.2f s\n",
              db->material.name().c_str(), db->sphere.incident_size(), records, (*q)->bins(),
              Seconds(t0));

  // Directions a renderer asks for: incident uniform in projected solid angle inside the
  // sampled range, outgoing over the whole sphere.
  constexpr int kPairs = 4096;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> in(kPairs), out(kPairs);
  std::vector<std::array<double, 3>> us(kPairs);
  const double zmin = std::cos(Radians(85));
  for (int i = 0; i < kPairs; ++i) {
    const double z = zmin + (1 - zmin) * u(rng), p = 2 * kPi * u(rng);
    const double r = std::sqrt(1 - z * z);
    in[i] = {r * std::cos(p), r * std::sin(p), z};
    const double zo = 2 * u(rng) - 1, po = 2 * kPi * u(rng), ro = std::sqrt(1 - zo * zo);
    out[i] = {ro * std::cos(po), ro * std::sin(po), zo};
    us[i] = {u(rng), u(rng), u(rng)};
  }
  std::vector<double> f((*q)->bins());
  auto rate = [&](const char* name, auto&& call) {
    double sink = 0;
    uint64_t n = 0;
    const double start = ThreadCpuSeconds();
    double elapsed = 0;
    while (elapsed < 1.0) {
      for (int i = 0; i < kPairs; ++i) sink += call(i);
      n += kPairs;
      elapsed = ThreadCpuSeconds() - start;
    }
    const double per_s = n / elapsed;
    std::printf("  %-28s %10.3f M/s per core  (%.0f ns of CPU per call, checksum %.3g)\n", name,
                per_s * 1e-6, 1e9 / per_s, sink / double(n));
    return per_s;
  };
  // First use between sampled thetas integrates the energy nodes (storage/query.cpp, Kappa):
  // a one-time cost, like the index, timed apart from the calls.
  {
    const double w0 = ThreadCpuSeconds();
    for (int i = 0; i < kPairs; ++i) (void)(*q)->Evaluate(in[i], out[i], f.data());
    std::printf("first pass over the %d pairs (with the energy nodes): %.2f s of CPU\n", kPairs,
                ThreadCpuSeconds() - w0);
  }
  std::printf("one thread:\n");
  const double eval = rate("BrdfQuery::Evaluate (20 bins)", [&](int i) {
    (void)(*q)->Evaluate(in[i], out[i], f.data());
    return f[0];
  });
  const double pdf = rate("BrdfQuery::Pdf", [&](int i) {
    absl::StatusOr<double> p = (*q)->Pdf(in[i], out[i]);
    return p.ok() ? *p : 0.0;
  });
  const double sample = rate("BrdfQuery::Sample", [&](int i) {
    absl::StatusOr<storage::BrdfSample> s = (*q)->Sample(in[i], us[i][0], us[i][1], us[i][2]);
    return s.ok() ? s->pdf : 0.0;
  });
  const double walter = rate("Walter-Beckmann (1 value)",
                             [&](int i) { return testing::WalterBrdf(in[i], out[i], 0.15, 1.3); });
  std::printf("ratios to the analytic model: Evaluate %.2f, Pdf %.2f, Sample %.2f\n", eval / walter,
              pdf / walter, sample / walter);
  std::printf("goal: >= 1 M evaluations/s/core: %s\n", eval >= 1e6 ? "met" : "NOT met");
  // The printed goal is enforced (issue 10 item 9): exit 1 below it.
  return eval >= 1e6 ? 0 : 1;
}

}  // namespace
}  // namespace gonio

int main(int argc, char** argv) { return gonio::Main(argc, argv); }
