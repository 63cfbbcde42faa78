// Full BRDF to a target (issue 31, Must show): `gonio run paint-rough-3 --theta 0,5,...,85
// --target-error 0.05` on two cores, timed as a process, against a 10^6-ray reference at theta 30
// (`gonio run paint-rough-3 --theta 30 --rays 1e6`, traced once and kept in the build tree, or at
// --reference). The error is the one the issue quotes: storage::BrdfQuery's point values at
// incident (30, 0) over the 45 directions theta_o 0, 10, ..., 80 x phi_o 0, 45, ..., 180, per bin
// the RMS of (run - reference) over the directions divided by the reference's mean there, then
// the RMS over the bins.
//
// Where the error goes: with --runs 2 or more (seeds 1, 2, ...) the spread of the runs about
// their mean gives their noise (runs with independent seeds: E|A - B|^2 = 2 Var), printed as the
// same relative RMS; what the RMS holds beyond it is resolution (the cells' bias) and the
// reference's own noise.
//
// Prints per run the wall time, the rays traced (sum over directions, and per incident theta) and
// the RMS; then the medians and their ratios to the targets (--max-seconds 15, --max-rms 0.06).
// Exits 1 past either. `--time cpu` judges the CPU seconds over the threads instead of the wall
// (what the wall would be on idle cores: a machine shared with other work stretches the wall).
// `--farm 1`: the first run's plan also goes to a gonio-coordinator with two one-thread
// gonio-workers on 127.0.0.1 (submit, watch, download), whose database must be the embedded
// run's bytes (exit 1 if not).
//
//   target_error_bench [--target 0.05] [--rays N (a plain run instead)] [--runs K]
//     [--thetas 0,5,...,85] [--threads 2] [--reference DB] [--reference-rays 1e6]
//     [--max-seconds 15] [--max-rms 0.06] [--extra "FLAGS"] [--time wall|cpu] [--farm 0|1]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/vec3.h"

namespace gonio {
namespace {

struct Values {
  std::vector<std::vector<double>> f;  // [direction][bin]
  uint64_t rays = 0;
  std::vector<std::pair<double, uint64_t>> per_theta;  // incident theta, its rays
};

double ChildrenCpu() {
  struct rusage u;
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Runs `command` through the shell; its wall time in seconds, or < 0 when it failed; its CPU
// seconds (user + system) into *cpu.
double Timed(const std::string& command, double* cpu = nullptr) {
  const auto start = std::chrono::steady_clock::now();
  const double cpu0 = ChildrenCpu();
  const int rc = std::system(command.c_str());
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (cpu) *cpu = ChildrenCpu() - cpu0;
  if (rc != 0) {
    std::fprintf(stderr, "failed (%d): %s\n", rc, command.c_str());
    return -1;
  }
  return s;
}

// The same plan on a gonio-coordinator with two one-thread gonio-workers on 127.0.0.1 (started
// and stopped by tests/common's helpers): submit, watch, download into `out`. Its wall seconds
// (submit to download), < 0 on a failure.
double OnFarm(const std::string& bin, const std::string& plan_flags, const std::string& dir,
              const std::string& out) {
  const std::string data = dir + "/farm-data";
  std::filesystem::remove_all(data);
  testing::Coordinator c;
  try {
    c = testing::StartCoordinator(data, dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "the coordinator did not start: %s\n", e.what());
    return -1;
  }
  const test_common::TempDir logs("gonio-farm");
  const auto workers = testing::StartWorkers(c, 2, logs);
  const std::string& address = c.address;
  const std::string job_file = dir + "/farm-job.txt";
  const auto start = std::chrono::steady_clock::now();
  double s = -1;
  if (Timed(bin + "/gonio submit paint-rough-3 " + plan_flags + " --coordinator " + address +
            " > " + job_file) >= 0) {
    std::string job = test_common::ReadFile(job_file);
    const size_t at = job.find("j-");
    job = at == std::string::npos ? "" : job.substr(at, job.find_first_of(" \n", at) - at);
    if (!job.empty() &&
        Timed(bin + "/gonio watch " + job + " --coordinator " + address + " > /dev/null") >= 0 &&
        Timed(bin + "/gonio download " + job + " -o " + out + " --coordinator " + address +
              " > /dev/null") >= 0) {
      s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
  }
  std::filesystem::remove_all(data);
  return s;
}

bool Evaluate(const std::string& path, Values* out) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), db.status().ToString().c_str());
    return false;
  }
  for (const proto::IncidentSample& s : db->sphere.incident()) {
    out->rays += s.rays();
    out->per_theta.emplace_back(s.incident().theta_deg(), s.rays());
  }
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  if (!q.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), q.status().ToString().c_str());
    return false;
  }
  proto::Direction in;
  in.set_theta_deg(30.0);
  in.set_phi_deg(0.0);
  for (int t = 0; t <= 80; t += 10) {
    for (int p = 0; p <= 180; p += 45) {
      std::vector<double> f((*q)->bins());
      if (absl::Status s = (*q)->Evaluate(in, DirectionFromAngles(t, p), f.data()); !s.ok()) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), s.ToString().c_str());
        return false;
      }
      out->f.push_back(std::move(f));
    }
  }
  return true;
}

// Per bin RMS over the directions of (a - b), over the mean of `ref`; then RMS over the bins.
double RelativeRms(const Values& a, const Values& b, const Values& ref) {
  const size_t nd = ref.f.size(), nb = ref.f[0].size();
  double total = 0.0;
  for (size_t k = 0; k < nb; ++k) {
    double ss = 0.0, mean = 0.0;
    for (size_t d = 0; d < nd; ++d) {
      const double e = a.f[d][k] - b.f[d][k];
      ss += e * e;
      mean += ref.f[d][k];
    }
    mean /= double(nd);
    const double rel = std::sqrt(ss / double(nd)) / mean;
    total += rel * rel;
  }
  return std::sqrt(total / double(nb));
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace
}  // namespace gonio

int main(int argc, char** argv) {
  using namespace gonio;
  double target = 0.05, max_seconds = 15, max_rms = 0.06, reference_rays = 1e6;
  long rays = 0;
  int runs = 1, threads = 2;
  bool farm = false, cpu_time = false;
  std::string thetas, extra, reference = std::string(GONIO_BINARY_DIR) + "/target_error_ref.db";
  for (int t = 0; t <= 85; t += 5) thetas += (thetas.empty() ? "" : ",") + std::to_string(t);
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--target")
      target = std::atof(v.c_str());
    else if (a == "--rays")
      rays = std::atol(v.c_str());
    else if (a == "--runs")
      runs = std::atoi(v.c_str());
    else if (a == "--thetas")
      thetas = v;
    else if (a == "--threads")
      threads = std::atoi(v.c_str());
    else if (a == "--reference")
      reference = v;
    else if (a == "--reference-rays")
      reference_rays = std::atof(v.c_str());
    else if (a == "--max-seconds")
      max_seconds = std::atof(v.c_str());
    else if (a == "--max-rms")
      max_rms = std::atof(v.c_str());
    else if (a == "--extra")
      extra = v;
    else if (a == "--farm")
      farm = v == "1";
    else if (a == "--time")
      cpu_time = v == "cpu";
    else {
      std::fprintf(stderr, "unknown flag %s\n", a.c_str());
      return 2;
    }
  }
  const std::string gonio = std::string(GONIO_BINARY_DIR) + "/bin/gonio";
  const std::string base = gonio + " run paint-rough-3 --threads " + std::to_string(threads);
  if (!std::filesystem::exists(reference)) {
    char r[64];
    std::snprintf(r, sizeof r, "%.0f", reference_rays);
    const double s = Timed(base + " --theta 30 --rays " + r + " -o " + reference + " > /dev/null");
    if (s < 0) return 1;
    std::printf("reference: %s rays at theta 30 in %.1f s, kept at %s\n", r, s, reference.c_str());
  }
  Values ref;
  if (!Evaluate(reference, &ref)) return 1;
  std::printf("reference %s: %llu rays at theta 30\n", reference.c_str(),
              static_cast<unsigned long long>(ref.rays));

  const std::string dir = std::filesystem::temp_directory_path().string();
  std::vector<double> walls, rmss;
  std::vector<Values> got;
  bool farm_same = true;
  for (int k = 0; k < runs; ++k) {
    const std::string out =
        dir + "/target_error_bench_" + std::to_string(::getpid()) + "_" + std::to_string(k) + ".db";
    char flags[96];
    if (rays > 0) {
      std::snprintf(flags, sizeof flags, " --rays %ld", rays);
    } else {
      std::snprintf(flags, sizeof flags, " --target-error %g", target);
    }
    const std::string plan_flags =
        "--theta " + thetas + flags + " --seed " + std::to_string(k + 1) + " " + extra;
    const std::string cmd = base + " " + plan_flags + " -o " + out + " > /dev/null";
    if (k == 0) std::printf("command: %s\n", cmd.c_str());
    double cpu = 0;
    const double s = Timed(cmd, &cpu);
    Values v;
    const bool ok = s >= 0 && Evaluate(out, &v);
    if (ok && farm && k == 0) {
      const std::string farm_out = out + ".farm";
      const double fs = OnFarm(std::string(GONIO_BINARY_DIR) + "/bin", plan_flags, dir, farm_out);
      farm_same = fs >= 0 && test_common::ReadFile(farm_out) == test_common::ReadFile(out);
      std::printf("the same plan on a coordinator with two one-thread workers: %.2f s wall, %s\n",
                  fs, farm_same ? "the same bytes" : "DIFFERENT BYTES (or failed)");
      std::filesystem::remove(farm_out);
    }
    std::filesystem::remove(out);
    if (!ok) return 1;
    const double rms = RelativeRms(v, ref, ref);
    // The CPU time says what the wall would be on two idle cores (a shared machine's wall is not).
    std::printf(
        "run %d (seed %d): %.2f s wall, %.2f s CPU (%.2f s on %d idle threads), %llu "
        "rays, relative RMS %.4f\n",
        k, k + 1, s, cpu, cpu / threads, threads, static_cast<unsigned long long>(v.rays), rms);
    std::printf("  rays per theta:");
    for (const auto& [theta, n] : v.per_theta)
      std::printf(" %g:%llu", theta, (unsigned long long)n);
    std::printf("\n");
    walls.push_back(cpu_time ? cpu / threads : s);
    rmss.push_back(rms);
    got.push_back(std::move(v));
  }
  if (runs >= 2) {
    // Noise: the runs' spread about their mean, sample variance (K - 1), per value.
    Values mean = got[0];
    for (auto& row : mean.f) std::fill(row.begin(), row.end(), 0.0);
    for (const Values& v : got) {
      for (size_t d = 0; d < v.f.size(); ++d) {
        for (size_t b = 0; b < v.f[d].size(); ++b) mean.f[d][b] += v.f[d][b] / runs;
      }
    }
    double ss = 0.0;
    for (const Values& v : got) {
      const double r = RelativeRms(v, mean, ref);
      ss += r * r;
    }
    const double noise = std::sqrt(ss / (runs - 1));
    const double rms = std::sqrt(std::accumulate(rmss.begin(), rmss.end(), 0.0,
                                                 [](double a, double r) { return a + r * r; }) /
                                 runs);
    std::printf(
        "noise of one run (spread of %d seeds): %.4f of the RMS %.4f; the rest, "
        "sqrt(RMS^2 - noise^2) = %.4f, is resolution and the reference's noise\n",
        runs, noise, rms, std::sqrt(std::max(0.0, rms * rms - noise * noise)));
  }
  const double wall = Median(walls), rms = Median(rmss);
  std::printf(
      "median: %.2f s %s (target %.0f s, ratio %.2f), relative RMS %.4f (target %.3f, "
      "ratio %.2f)\n",
      wall, cpu_time ? "CPU / threads" : "wall", max_seconds, wall / max_seconds, rms, max_rms,
      rms / max_rms);
  const bool pass = wall <= max_seconds && rms <= max_rms && farm_same;
  std::printf("%s\n", pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}
