// `gonio design --target --method surface` at full size (issue 29): paint-rough-3's top roughness
// and pigment size recovered from the readings (gonio measure --json) of a run at known values
// off the grid's nodes. Prints the recovered values and their errors against the 10% of the Must
// show, the runs, the wall time, and that time over one run's (a single `gonio sweep` variant of
// the same plan) -- the cost of the search in runs. Exits non-zero when a value misses by 10% or
// more (unless --no-check).
//   cmake --build BUILD --target design_readings_bench gonio
//   BUILD/bin/design_readings_bench [--rays 20000] [--grid 7] [--rms 1.5:4.5] [--diameter 40:120]
//       [--method surface|search] [--max-local 40] [--threads 2]
// The suite runs a short version (--rays 500 --grid 3 --no-check: it runs and prints);
// tests/design's design_paint_test checks the recovery at 2000 rays over 2:4 x 50:100.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

constexpr double kTrueRms = 2.6, kTrueDiameter = 70;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Runs `command` with stdout to `out`; exits on failure.
void Run(const std::string& command, const std::string& out) {
  const std::string full = command + " > '" + out + "'";
  if (std::system(full.c_str()) != 0) {
    std::fprintf(stderr, "failed: %s\n", full.c_str());
    std::exit(1);
  }
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The number after "\"KEY\": " in `json` (the first one).
double NumberAfter(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) {
    std::fprintf(stderr, "no %s in %s\n", key.c_str(), json.c_str());
    std::exit(1);
  }
  return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  std::string rays = "20000", grid = "7", max_local = "40", threads = "2", method = "surface";
  std::string rms_box = "1.5:4.5", diameter_box = "40:120";
  bool check = true;
  for (int i = 1; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--no-check") {
      check = false;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s needs a value\n", flag.c_str());
      return 2;
    }
    if (flag == "--rays")
      rays = argv[i + 1];
    else if (flag == "--grid")
      grid = argv[i + 1];
    else if (flag == "--max-local")
      max_local = argv[i + 1];
    else if (flag == "--threads")
      threads = argv[i + 1];
    else if (flag == "--method")
      method = argv[i + 1];
    else if (flag == "--rms")
      rms_box = argv[i + 1];
    else if (flag == "--diameter")
      diameter_box = argv[i + 1];
    else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  const std::string gonio = std::string(GONIO_BIN_DIR) + "/gonio";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("design-readings-bench-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string d = dir.string();
  const std::string plan = " --theta 20,45,60,85 --rays " + rays + " --threads " + threads;
  double t0 = Now();
  Run(gonio + " sweep paint-rough-3 --set layers[0].top.gaussian.rms_height_um=2.6 --set " +
          "layers[0].spheres.diameter_um=70" + plan + " --quiet --json -o " + d + "/made",
      d + "/made.json");
  const double one_run = Now() - t0;
  const std::string made = Slurp(d + "/made.json");
  const size_t at = made.find("\"database\": \"");
  const std::string db = made.substr(at + 13, made.find('"', at + 13) - at - 13);
  Run(gonio + " measure '" + db + "' --only gloss,multiangle --samples 16384 --json",
      d + "/target.json");
  t0 = Now();
  Run(gonio + " design paint-rough-3 --vary layers[0].top.gaussian.rms_height_um=" + rms_box +
          " --vary layers[0].spheres.diameter_um=" + diameter_box + " --target @" + d +
          "/target.json --rays " + rays + " --grid " + grid + " --max-local " + max_local +
          " --method " + method + " --threads " + threads + " --json",
      d + "/design.json");
  const double seconds = Now() - t0;
  const std::string j = Slurp(d + "/design.json");
  const double rms = NumberAfter(j, "layers[0].top.gaussian.rms_height_um");
  const double diameter = NumberAfter(j, "layers[0].spheres.diameter_um");
  const double evaluations = NumberAfter(j, "evaluations");
  const double rms_error = std::abs(rms / kTrueRms - 1),
               d_error = std::abs(diameter / kTrueDiameter - 1);
  std::printf(
      "paint-rough-3, %s rays per direction, method %s, grid %s, box rms %s x diameter %s, %s "
      "threads\n",
      rays.c_str(), method.c_str(), grid.c_str(), rms_box.c_str(), diameter_box.c_str(),
      threads.c_str());
  std::printf("rms_height_um: recovered %.4f, true %g, error %.2f%% (%.2f of the 10%% allowed)\n",
              rms, kTrueRms, 100 * rms_error, rms_error / 0.1);
  std::printf("diameter_um:   recovered %.3f, true %g, error %.2f%% (%.2f of the 10%% allowed)\n",
              diameter, kTrueDiameter, 100 * d_error, d_error / 0.1);
  std::printf("residual %.4g (colour %.4g, gloss %.4g), confirmation %.4g\n",
              NumberAfter(j, "residual"), NumberAfter(j, "colour_residual"),
              NumberAfter(j, "gloss_residual"), NumberAfter(j, "confirmation_residual"));
  std::printf("%g runs in %.1f s; one run %.2f s; time / one run %.1f\n", evaluations, seconds,
              one_run, seconds / one_run);
  std::filesystem::remove_all(dir);
  return !check || (rms_error < 0.1 && d_error < 0.1) ? 0 : 1;
}
