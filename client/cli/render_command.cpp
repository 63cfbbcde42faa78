#include "render_command.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gonio/client/remote.h"
#include "gonio/render/image.h"
#include "gonio/render/scenes.h"
#include "gonio/storage/database.h"

namespace gonio::client::internal {

std::function<void(int, int)> RenderProgress(const std::string& label) {
  struct State {
    bool tty = ::isatty(::fileno(stderr)) == 1;
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    int last_decile = -1;
  };
  auto st = std::make_shared<State>();
  return [st, label](int done, int total) {
    const double frac = total > 0 ? double(done) / total : 1.0;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - st->start).count();
    const int eta = frac > 0 ? int(elapsed * (1 - frac) / frac + 0.5) : 0;
    constexpr int kWidth = 30;
    const int filled = int(frac * kWidth);
    const std::string bar = std::string(filled, '#') + std::string(kWidth - filled, '.');
    const std::string line =
        absl::StrCat(label, " [", bar, "] ", done, "/", total, " rows ", int(frac * 100), "%  ETA ",
                     eta / 60, ":", eta % 60 < 10 ? "0" : "", eta % 60);
    if (st->tty) {
      std::fprintf(stderr, "\r%s", line.c_str());
      if (done == total) std::fprintf(stderr, "\n");
    } else if (int(frac * 10) != st->last_decile) {
      st->last_decile = int(frac * 10);
      std::fprintf(stderr, "%s\n", line.c_str());
    }
    std::fflush(stderr);
  };
}

std::string DefaultCacheDir() {
  if (const char* d = std::getenv("GONIO_CACHE_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_CACHE_HOME"); d && *d) return absl::StrCat(d, "/gonio");
  if (const char* d = std::getenv("HOME"); d && *d) return absl::StrCat(d, "/.cache/gonio");
  return ".gonio-cache";
}

absl::Status ParseSize(const std::string& text, int* width, int* height) {
  std::vector<std::string> parts = absl::StrSplit(text, 'x');
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], width) ||
      !absl::SimpleAtoi(parts[1], height)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--size: '", text, "' is not WIDTHxHEIGHT (e.g. 320x240)"));
  }
  if (*width < 1 || *height < 1 || *width > 16384 || *height > 16384) {
    return absl::InvalidArgumentError(
        absl::StrCat("--size: ", text, " must be at least 1x1 and at most 16384x16384"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> FetchJobDatabase(const std::string& coordinator,
                                             const std::string& job_id,
                                             const std::string& cache_dir) {
  std::shared_ptr<grpc::Channel> channel = MakeChannel(coordinator);
  {
    auto jobs = proto::JobService::NewStub(channel);
    proto::GetJobRequest request;
    request.set_job_id(job_id);
    proto::JobStatus status;
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    if (absl::Status s = FromGrpc(jobs->Get(&context, request, &status), "job " + job_id);
        !s.ok()) {
      return s;
    }
    if (status.state() != proto::SUCCEEDED) {
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", job_id, " is ", proto::JobState_Name(status.state()), " (", status.tasks_done(),
          "/", status.tasks_total(), " tasks", status.error().empty() ? "" : ": ", status.error(),
          "); only a SUCCEEDED job has a database to render (gonio watch ", job_id, ")"));
    }
  }
  auto brdf = proto::BrdfService::NewStub(channel);
  proto::DescribeRequest request;
  request.set_job_id(job_id);
  proto::DescribeResponse described;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  if (absl::Status s = FromGrpc(brdf->Describe(&context, request, &described), "job " + job_id);
      !s.ok()) {
    return s;
  }
  std::error_code ec;
  std::filesystem::create_directories(cache_dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(cache_dir, ": ", ec.message()));
  const std::string path = absl::StrCat(cache_dir, "/", described.sha256(), ".db");
  if (std::filesystem::exists(path)) {
    absl::StatusOr<std::string> sha = storage::FileSha256(path);
    if (sha.ok() && *sha == described.sha256()) return path;  // cached and intact
  }
  absl::StatusOr<DownloadResult> got = DownloadDatabase(*brdf, job_id, path);
  if (!got.ok()) return got.status();
  if (got->sha256 != described.sha256()) {
    // The job's file changed between Describe and Download: keep it under its own name.
    const std::string actual = absl::StrCat(cache_dir, "/", got->sha256, ".db");
    std::filesystem::rename(path, actual, ec);
    return ec ? path : actual;
  }
  return path;
}

namespace {

struct RenderFlags {
  std::string db, job, coordinator = DefaultCoordinator(), cache_dir;
  std::string scene = "sphere", light = "window", env = "none", size = "320x240", out;
  int spp = 16, threads = 0;
  uint64_t seed = 1;
  double exposure = 0, noise = 0;
  int max_spp = 8192;
  bool quiet = false;
  bool stokes = false;
  double polarizer_deg = std::numeric_limits<double>::quiet_NaN();  // NaN: none
};

absl::Status RunRender(const RenderFlags& f) {
  if (f.db.empty() == f.job.empty()) {
    return absl::InvalidArgumentError("render: give a database file DB or --job ID (one of them)");
  }
  if (absl::Status s = render::CheckSceneOptions({f.scene, f.light, f.env}); !s.ok()) return s;
  render::RenderOptions opt;
  if (absl::Status s = ParseSize(f.size, &opt.width, &opt.height); !s.ok()) return s;
  if (f.spp < 1) return absl::InvalidArgumentError(absl::StrCat("--spp: must be at least 1"));
  if (f.noise < 0 || !std::isfinite(f.noise) || f.noise >= 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--noise: must be a fraction between 0 and 1 (e.g. 0.02 for 2%), got ", f.noise));
  }
  if (f.max_spp < f.spp) {
    return absl::InvalidArgumentError(
        absl::StrCat("--max-spp: must be at least --spp (", f.spp, "), got ", f.max_spp));
  }
  if (!render::IsImagePath(f.out)) {
    return absl::InvalidArgumentError(
        absl::StrCat("-o: '", f.out, "' must end in .png, .exr or .pfm"));
  }
  if (f.stokes && !absl::EndsWithIgnoreCase(f.out, ".exr")) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--stokes: the four Stokes images are EXR layers: -o must end in .exr, got '", f.out,
        "' (for a picture through a polarizer: --polarizer ANGLE -o IMAGE.png)"));
  }
  if (std::isinf(f.polarizer_deg)) {
    return absl::InvalidArgumentError("--polarizer: must be an angle in degrees");
  }
  std::string path = f.db;
  if (!f.job.empty()) {
    absl::StatusOr<std::string> fetched = FetchJobDatabase(
        f.coordinator, f.job, f.cache_dir.empty() ? DefaultCacheDir() : f.cache_dir);
    if (!fetched.ok()) return fetched.status();
    path = *fetched;
  }
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> query =
      storage::BrdfQuery::Create(db->sphere);
  if (!query.ok()) return query.status();
  const std::string what = f.job.empty() ? path : absl::StrCat("job ", f.job);
  if (absl::Status s = render::CheckIncidentCoverage(**query, what); !s.ok()) return s;
  absl::StatusOr<render::Scene> scene = render::BuildStandardScene(
      {f.scene, f.light, f.env}, std::make_shared<render::DatabaseBsdf>(*query),
      render::BinsOf(**query));
  if (!scene.ok()) return scene.status();
  opt.spp = f.spp;
  opt.seed = f.seed;
  opt.threads = f.threads;
  opt.noise_target = f.noise;
  opt.max_spp = f.max_spp;
  opt.stokes = f.stokes;
  opt.polarizer_deg = f.polarizer_deg;
  if (opt.polarized() && !(*query)->polarimetric()) {
    std::fprintf(stderr,
                 "render: %s has no Mueller records (run it with --polarimetric): it renders as "
                 "an ideal depolarizer\n",
                 what.c_str());
  }
  // A PNG clips at Y = 2^-exposure; EXR and PFM keep everything.
  const bool png = absl::EndsWithIgnoreCase(f.out, ".png");
  opt.display_white = png ? std::exp2(-f.exposure) : 0.0;
  if (!f.quiet) {
    opt.progress = RenderProgress("render");
    opt.pass_report = [&f](const render::PassReport& r) {
      std::fprintf(stderr, "render: pass %d: %.1f paths per pixel, noise %.2f%% (target %.2f%%)",
                   r.pass, r.mean_spp, 100 * r.noise, 100 * f.noise);
      if (r.seconds_left > 0) std::fprintf(stderr, ", estimated %.0f s more", r.seconds_left);
      std::fprintf(stderr, "\n");
    };
  }
  absl::StatusOr<render::RenderedImage> img = render::Render(*scene, opt);
  if (!img.ok()) return img.status();
  if (f.stokes) {
    if (absl::Status s =
            render::WriteStokesExr(f.out, img->width, img->height, img->stokes_rgb, f.exposure);
        !s.ok()) {
      return s;
    }
  } else {
    render::RgbImage rgb{img->width, img->height, img->rgb};
    if (absl::Status s = render::WriteImage(f.out, rgb, f.exposure); !s.ok()) return s;
  }
  const double pixels = double(img->width) * img->height;
  std::printf(
      "wrote %s (%dx%d, %.1f spp in %d pass%s, noise %.2f%%%s, speckle %.2f%%, %s, %.1f s, "
      "%.3g path samples/s)\n",
      f.out.c_str(), img->width, img->height, double(img->paths) / pixels, img->passes,
      img->passes == 1 ? "" : "es", 100 * img->noise,
      f.noise > 0 ? (img->reached_target ? " (target reached)" : " (target NOT reached)") : "",
      100 * render::Speckle(*img, opt.display_white), db->material.name().c_str(), img->seconds,
      img->seconds > 0 ? double(img->paths) / img->seconds : 0.0);
  return absl::OkStatus();
}

}  // namespace

void AddRenderCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<RenderFlags>();
  CLI::App* cmd = app->add_subcommand(
      "render", "a spectral rendering of a BRDF database (paper 3.5): PNG, EXR or PFM");
  cmd->add_option("DB", f->db, "BRDF database file (or --job)");
  cmd->add_option("--job", f->job, "render a finished job's database, fetched from the coordinator")
      ->type_name("ID");
  cmd->add_option("--coordinator", f->coordinator,
                  "coordinator address (default: $GONIO_COORDINATOR, then localhost:50051)")
      ->type_name("ADDR");
  cmd->add_option("--cache-dir", f->cache_dir,
                  "where --job keeps downloaded databases by SHA-256 (default: $GONIO_CACHE_DIR, "
                  "$XDG_CACHE_HOME/gonio or ~/.cache/gonio)")
      ->type_name("DIR");
  cmd->add_option("--scene", f->scene, "sphere, torus, teapot or plane (default sphere)");
  cmd->add_option("--light", f->light, "window (a four-paned area light) or none (default window)");
  cmd->add_option("--env", f->env,
                  "none, white (uniform, no floor: a white furnace) or sky (default none)");
  cmd->add_option("--size", f->size, "image size (default 320x240)")->type_name("WxH");
  cmd->add_option("--spp", f->spp, "paths per pixel (default 16; with --noise, the first pass's)")
      ->type_name("N");
  cmd->add_option("--noise", f->noise,
                  "render in passes, more paths where the noise is, until the noise estimate "
                  "(mean standard error of the lit pixels' Y over their mean Y) is at most "
                  "TARGET, e.g. 0.02; prints each pass and the estimated time left")
      ->type_name("TARGET");
  cmd->add_option("--max-spp", f->max_spp,
                  "with --noise: at most this many paths in a pixel "
                  "(default 8192)")
      ->type_name("N");
  cmd->add_option("--seed", f->seed, "random seed; the same seed gives the same image (default 1)")
      ->type_name("S");
  cmd->add_option("--exposure", f->exposure, "exposure in stops (default 0)")->type_name("STOPS");
  cmd->add_option("--threads", f->threads, "threads (default: all)")->type_name("N");
  cmd->add_flag("-q,--quiet", f->quiet, "no progress bar");
  cmd->add_flag("--stokes", f->stokes,
                "polarized paths: write the Stokes images S0..S3 as layers of the EXR (camera "
                "frame x = image right, y = image up; R, G, B = S0); needs a database run with "
                "--polarimetric to show polarization");
  cmd->add_option("--polarizer", f->polarizer_deg,
                  "an ideal linear polarizer in front of the camera, its transmission axis at "
                  "ANGLE degrees from image right towards image up: the image is the light "
                  "through it, (S0 + S1 cos 2a + S2 sin 2a) / 2")
      ->type_name("ANGLE");
  cmd->add_option("-o,--out", f->out, "IMAGE.png (sRGB), .exr or .pfm (linear sRGB)")->required();
  cmd->footer(
      "Examples:\n"
      "  gonio render pearl.db --scene teapot --size 640x480 -o pearl.png\n"
      "  gonio render paint.db --env white --scene sphere -o furnace.exr\n"
      "  gonio render glass-p.db --scene plane --stokes -o stokes.exr\n"
      "  gonio render glass-p.db --scene plane --polarizer 90 -o through-polarizer.png");
  cmd->callback([f, select] { select([f] { return RunRender(*f); }); });
}

}  // namespace gonio::client::internal
