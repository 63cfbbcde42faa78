// The cost of polarimetric records (issue 32): CPU seconds of a polarimetric task against the
// same plain task (one thread, median of --repeat runs, process CPU time), and the records' bytes
// in the database (the JSON text of ratio and variance, plus the mueller table's value and
// variance) and the whole file's. Targets: CPU <= 1.5x, records' bytes <= 17x. Exits 1 when a
// ratio misses its target.
//   cmake --build BUILD --target polarimetric_cost_bench && BUILD/bin/polarimetric_cost_bench
//   [--repeat 3] [--rays 4000]
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "gonio/client/presets.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/worker/tracer.h"

namespace {

using namespace gonio;

double CpuSeconds() { return double(std::clock()) / CLOCKS_PER_SEC; }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Sum of the byte lengths of `sql`'s first column over its rows.
long long Bytes(const std::string& path, const char* sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* s = nullptr;
  long long n = 0;
  if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) == SQLITE_OK) {
    if (sqlite3_step(s) == SQLITE_ROW) n = sqlite3_column_int64(s, 0);
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return n;
}

struct Run {
  double cpu = 0;
  std::string db;
};

Run Trace(const proto::Material& m, const std::vector<double>& thetas, uint64_t rays,
          bool polarimetric, const std::string& db_path) {
  proto::SamplingPlan p;
  for (double t : thetas) p.add_theta_deg(t);
  p.set_rays(rays);
  p.set_polarimetric(polarimetric);
  const proto::SamplingPlan plan = proto::WithDefaults(p);
  std::vector<proto::CaptureTree> trees;
  worker::TraceOptions opt;
  opt.threads = 1;
  const double start = CpuSeconds();
  for (size_t i = 0; i < thetas.size(); ++i) {
    proto::Direction in;
    in.set_theta_deg(thetas[i]);
    absl::StatusOr<proto::CaptureTree> t = worker::TraceTask(m, plan, uint32_t(i), in, opt);
    if (!t.ok()) {
      std::fprintf(stderr, "%s\n", std::string(t.status().message()).c_str());
      std::exit(2);
    }
    trees.push_back(*std::move(t));
  }
  Run r;
  r.cpu = CpuSeconds() - start;
  absl::StatusOr<proto::BrdfSphere> sphere = storage::MergeCaptureTrees(m, plan, std::move(trees));
  if (!sphere.ok()) std::exit(2);
  storage::BrdfDatabase db{m, p, *std::move(sphere)};
  if (!storage::WriteBrdfDatabase(db_path, db).ok()) std::exit(2);
  r.db = db_path;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 3;
  uint64_t rays = 4000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--repeat")) repeat = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--rays")) rays = std::strtoull(argv[i + 1], nullptr, 10);
  }
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "gonio-polar-bench";
  std::filesystem::create_directories(dir);
  bool ok = true;
  struct Case {
    const char* preset;
    std::vector<double> thetas;
    uint64_t rays;
  };
  for (const Case& c :
       {Case{"paint-rough-1.5", {0, 30, 60}, rays}, Case{"thin-film-310.5", {0, 30, 60}, 100000}}) {
    absl::StatusOr<proto::Material> m = client::LoadPreset(c.preset);
    if (!m.ok()) return 2;
    std::vector<double> plain_cpu, polar_cpu;
    Run plain, polar;
    for (int k = 0; k < repeat; ++k) {
      plain = Trace(*m, c.thetas, c.rays, false, (dir / "plain.db").string());
      polar = Trace(*m, c.thetas, c.rays, true, (dir / "polar.db").string());
      plain_cpu.push_back(plain.cpu);
      polar_cpu.push_back(polar.cpu);
    }
    const char* kRecords =
        "SELECT total(length(ratio) + length(variance) + 4 * 8) FROM records";  // + the integers
    const long long rec_plain = Bytes(plain.db, kRecords);
    const long long rec_polar =
        rec_plain == 0
            ? 0
            : Bytes(polar.db, kRecords) +
                  Bytes(polar.db,
                        "SELECT total(length(value) + length(variance) + 8) FROM mueller");
    const double cpu_ratio = Median(polar_cpu) / Median(plain_cpu);
    const double byte_ratio = double(rec_polar) / double(rec_plain);
    const double file_ratio =
        double(std::filesystem::file_size(polar.db)) / double(std::filesystem::file_size(plain.db));
    std::printf(
        "%s, %zu directions x %llu rays, 1 thread, median of %d: CPU plain %.3f s, polarimetric "
        "%.3f s, ratio %.3f (target <= 1.5); records' bytes %lld vs %lld, ratio %.2f (target <= "
        "17); database file ratio %.2f\n",
        c.preset, c.thetas.size(), (unsigned long long)c.rays, repeat, Median(plain_cpu),
        Median(polar_cpu), cpu_ratio, rec_plain, rec_polar, byte_ratio, file_ratio);
    ok &= cpu_ratio <= 1.5 && byte_ratio <= 17.0;
  }
  std::filesystem::remove_all(dir);
  return ok ? 0 : 1;
}
