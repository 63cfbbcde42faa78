#include "plot_command.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gonio/client/remote.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "json_writer.h"
#include "plot.h"
#include "sampling_flags.h"
#include "sweep_plot.h"

namespace gonio::client::internal {
namespace {

absl::Status ParseSize(const std::string& text, int* width, int* height) {
  const std::vector<std::string> parts = absl::StrSplit(text, absl::ByAnyChar("xX"));
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], width) ||
      !absl::SimpleAtoi(parts[1], height)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--size: expected WIDTHxHEIGHT in pixels (e.g. 1200x800), got '", text, "'"));
  }
  if (*width <= 0 || *height <= 0 || *width > 16384 || *height > 16384) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--size: width and height must be in [1, 16384] pixels, got ", *width, "x", *height));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::filesystem::path> CacheDir() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && *xdg == '/') return std::filesystem::path(xdg) / "gonio";
  const char* home = std::getenv("HOME");
  if (home && *home) return std::filesystem::path(home) / ".cache" / "gonio";
  return absl::FailedPreconditionError("--job: no cache directory (set XDG_CACHE_HOME or HOME)");
}

}  // namespace

absl::StatusOr<std::string> FetchJobDatabase(const std::string& coordinator,
                                             const std::string& job) {
  auto brdf = proto::BrdfService::NewStub(MakeChannel(coordinator));
  proto::DescribeRequest request;
  request.set_job_id(job);
  proto::DescribeResponse description;
  grpc::ClientContext context;
  SetDeadline(context, kCallSeconds);
  const grpc::Status s = brdf->Describe(&context, request, &description);
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return absl::UnavailableError(
        absl::StrCat("coordinator at ", coordinator, " unavailable: ", s.error_message()));
  }
  if (!s.ok()) return FromGrpc(s, "job " + job);
  if (description.sha256().size() != 64) {
    return absl::DataLossError(absl::StrCat("job ", job, ": the coordinator sent no checksum"));
  }
  absl::StatusOr<std::filesystem::path> dir = CacheDir();
  if (!dir.ok()) return dir.status();
  std::error_code ec;
  std::filesystem::create_directories(*dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat(dir->string(), ": cannot create the cache directory: ", ec.message()));
  }
  const std::string path = (*dir / (description.sha256() + ".db")).string();
  if (std::filesystem::exists(path)) {
    absl::StatusOr<std::string> sha = storage::FileSha256(path);
    if (sha.ok() && *sha == description.sha256()) return path;
  }
  absl::StatusOr<DownloadResult> got = DownloadDatabase(*brdf, job, path);
  if (!got.ok()) return got.status();
  if (got->sha256 != description.sha256()) {
    std::filesystem::remove(path, ec);
    return absl::DataLossError(absl::StrCat("job ", job, ": downloaded sha256 ", got->sha256,
                                            " differs from the described ", description.sha256()));
  }
  return path;
}

namespace {

std::string RgbJson(const Rgb& c) { return JsonNumbers({c.r, c.g, c.b}); }

// --polarization's numbers of one direction (null without the flag or where no light leaves).
std::string PolarJson(const plot::Polarization& p) {
  if (!p.lit) return "null";
  return JsonObject().Number("dolp", p.dolp).Number("aop_deg", p.aop_deg).str();
}

std::string PlotJson(const plot::PlotData& d, const plot::PlotLayout& L, const std::string& db,
                     const std::string& out) {
  std::vector<std::string> directions, curves;
  std::vector<double> luminance;
  std::vector<std::string> colours;
  for (const plot::SlicePoint& p : d.slice) {
    directions.push_back(JsonObject()
                             .Number("angle_deg", p.angle_deg)
                             .Number("theta_deg", p.theta_deg)
                             .Number("phi_deg", p.phi_deg)
                             .str());
    luminance.push_back(p.luminance);
    colours.push_back(RgbJson(p.colour));
  }
  for (int b : d.curve_bins) {
    std::vector<double> v;
    for (const plot::SlicePoint& p : d.slice) v.push_back(p.value[b]);
    curves.push_back(JsonObject()
                         .String("label", absl::StrCat(d.wavelength_nm[b], " nm"))
                         .Integer("bin", b)
                         .Number("wavelength_nm", d.wavelength_nm[b])
                         .Numbers("values", v)
                         .str());
  }
  curves.push_back(JsonObject()
                       .String("label", "luminance Y")
                       .Numbers("values", luminance)
                       .Raw("srgb", JsonArray(colours))
                       .str());
  std::vector<std::string> cells;
  for (const plot::MapCell& c : d.map) {
    cells.push_back(JsonObject()
                        .Integer("i", c.i)
                        .Integer("j", c.j)
                        .Number("theta_deg", c.theta_deg)
                        .Number("phi_deg", c.phi_deg)
                        .Numbers("value", c.value)
                        .Number("luminance", c.luminance)
                        .Raw("srgb", RgbJson(c.colour))
                        .Raw("polarization", PolarJson(c.polar))
                        .str());
  }
  const plot::PolarAxes& A = L.polar;
  return JsonObject()
      .String("database", db)
      .String("output", out)
      .String("material", d.material)
      .String("plan", d.plan)
      .Number("theta_deg", d.theta_deg)
      .Number("phi_deg", d.phi_deg)
      .Bool("interpolated", d.interpolated)
      .Numbers("wavelengths_nm", d.wavelength_nm)
      .Raw("slice", JsonObject()
                        .Bool("log_scale", d.log_scale)
                        .Bool("transmission", d.has_transmission)
                        .Raw("mirror", JsonObject()
                                           .Number("theta_deg", d.mirror.theta_deg)
                                           .Number("phi_deg", d.mirror.phi_deg)
                                           .Numbers("value", d.mirror.value)
                                           .Number("luminance", d.mirror.luminance)
                                           .Bool("peak_marked_on_map", d.mirror_peak)
                                           .Raw("polarization", PolarJson(d.mirror.polar))
                                           .str())
                        .Number("log_floor", d.log_floor)
                        .Raw("spike", JsonObject()
                                          .Bool("present", d.spike)
                                          .Number("angle_deg", d.spike_angle_deg)
                                          .Number("luminance", d.spike_luminance)
                                          .Number("max_value", d.spike_max_value)
                                          .str())
                        .Raw("directions", JsonArray(directions))
                        .Raw("curves", JsonArray(curves))
                        .str())
      .Raw("albedo", JsonObject()
                         .Numbers("wavelengths_nm", d.wavelength_nm)
                         .Numbers("reflectance", d.reflectance)
                         .Numbers("reflectance_sigma", d.reflectance_sigma)
                         .Numbers("transmittance", d.transmittance)
                         .Numbers("transmittance_sigma", d.transmittance_sigma)
                         .Raw("srgb", RgbJson(d.albedo_colour))
                         .str())
      .Raw("map", JsonObject()
                      .Integer("grid", d.map_grid)
                      .String("projection",
                              "azimuthal equidistant: radius theta/90, "
                              "light's azimuth to the left")
                      .Number("scale", d.map_scale)
                      .Raw("bar", JsonObject()
                                      .Raw("linear_srgb", RgbJson(d.bar_colour))
                                      .Number("max_luminance", d.bar_max_luminance)
                                      .str())
                      .Raw("cells", JsonArray(cells))
                      .str())
      .Raw("layout", JsonObject()
                         .Integer("width", L.width)
                         .Integer("height", L.height)
                         .Raw("polar", JsonObject()
                                           .Number("cx", A.cx)
                                           .Number("cy", A.cy)
                                           .Number("radius", A.radius)
                                           .Bool("log_scale", A.log_scale)
                                           .Number("r_max", A.r_max)
                                           .Number("r_min", A.r_min)
                                           .str())
                         .Raw("map", JsonObject()
                                         .Number("cx", L.map_cx)
                                         .Number("cy", L.map_cy)
                                         .Number("radius", L.map_radius)
                                         .str())
                         .Raw("polarization", JsonObject()
                                                  .Bool("drawn", d.polarization)
                                                  .Number("dolp_cx", L.dolp_cx)
                                                  .Number("aop_cx", L.aop_cx)
                                                  .Number("cy", L.polar_cy)
                                                  .Number("radius", L.polar_radius)
                                                  .str())
                         .str())
      .str();
}

}  // namespace

void AddPlotFlags(CLI::App* cmd, PlotFlags* f) {
  cmd->add_option("DB", f->db, "BRDF database file (or --job)");
  cmd->add_option("--job", f->job, "plot a finished job's database, fetched from the coordinator")
      ->type_name("ID");
  f->theta_opt =
      cmd->add_option("--theta", f->theta,
                      "incident theta, degrees (inside the sampled range; required but with "
                      "--sweep)")
          ->type_name("T");
  cmd->add_option("--sweep", f->sweep,
                  "plot a sweep instead (gonio sweep -o DIR): gloss and L* against the first "
                  "swept parameter, and the CIELAB a*-b* trajectory of each angle")
      ->type_name("DIR");
  cmd->add_option("--phi", f->phi, "incident phi, degrees (default 0)")->type_name("P");
  cmd->add_option("-o,--out", f->out, "picture to write: FILE.png or FILE.svg")->required();
  cmd->add_option("--size", f->size,
                  "picture size in pixels (default 1200x800; 1200x1200 with --polarization)")
      ->type_name("WxH");
  cmd->add_option("--wavelengths-nm", f->wavelengths,
                  "wavelengths of the slice's curves (default: five bins across the spectrum)")
      ->type_name("LIST");
  cmd->add_flag("--log", f->log,
                "the slice's radius on a log scale, down to a floor taken from the data (a "
                "decade at or below its 5th percentile) or --floor");
  cmd->add_option("--floor", f->floor, "with --log: the value at the centre, 1/sr")->type_name("F");
  cmd->add_option("--map-grid", f->map_grid, "hemisphere map cells across (default 64)")
      ->type_name("N");
  cmd->add_option("--step", f->step, "angular step of the slice, degrees (default 1)")
      ->type_name("DEG");
  cmd->add_flag("--polarization", f->polarization,
                "also draw the degree and angle of linear polarization for unpolarized light "
                "over the hemisphere (a database run with --polarimetric)");
  cmd->add_flag("--json", f->json, "also print the plotted numbers as JSON");
}

absl::Status RunPlot(const PlotFlags& f) {
  int width = 0, height = 0;
  const std::string size = !f.size.empty()  ? f.size
                           : f.polarization ? std::string("1200x1200")
                                            : "1200x800";
  if (absl::Status s = ParseSize(size, &width, &height); !s.ok()) return s;
  if (absl::StatusOr<plot::ImageFormat> fmt = plot::FormatForPath(f.out); !fmt.ok()) {
    return fmt.status();
  }
  if (!f.sweep.empty()) {
    if (!f.db.empty() || !f.job.empty()) {
      return absl::InvalidArgumentError("plot: give a database (DB or --job) or --sweep DIR");
    }
    absl::StatusOr<plot::SweepPlotData> d = plot::ReadSweepPlotData(f.sweep);
    if (!d.ok()) return d.status();
    if (absl::Status s = plot::DrawSweepPlot(*d, width, height, f.out); !s.ok()) return s;
    if (f.json) {
      std::vector<std::string> series, traj;
      for (const auto* group : {&d->gloss, &d->lightness}) {
        for (const plot::SweepSeries& x : *group) {
          series.push_back(JsonObject().String("label", x.label).Numbers("values", x.value).str());
        }
      }
      for (const plot::SweepTrajectory& t : d->trajectories) {
        traj.push_back(JsonObject()
                           .String("label", t.label)
                           .Numbers("l", t.l)
                           .Numbers("a", t.a)
                           .Numbers("b", t.b)
                           .str());
      }
      std::printf("%s\n", JsonObject()
                              .String("sweep", f.sweep)
                              .String("out", f.out)
                              .String("parameter", d->parameter)
                              .Numbers("x", d->x)
                              .Raw("series", JsonArray(series))
                              .Raw("trajectories", JsonArray(traj))
                              .str()
                              .c_str());
    } else {
      std::printf("wrote %s (%zu runs of %s)\n", f.out.c_str(), d->x.size(), d->parameter.c_str());
    }
    return absl::OkStatus();
  }
  if (f.theta_opt != nullptr && f.theta_opt->count() == 0) {
    return absl::InvalidArgumentError("plot: --theta is required (or --sweep DIR)");
  }
  if (f.db.empty() == f.job.empty()) {
    return absl::InvalidArgumentError("plot: give either a database file DB or --job ID");
  }
  plot::PlotRequest request;
  request.theta_deg = f.theta;
  request.phi_deg = f.phi;
  request.log_scale = f.log;
  request.log_floor = f.floor;
  request.map_grid = f.map_grid;
  request.slice_step_deg = f.step;
  request.polarization = f.polarization;
  if (!f.wavelengths.empty()) {
    absl::StatusOr<std::vector<double>> nm = ParseList("--wavelengths-nm", f.wavelengths);
    if (!nm.ok()) return nm.status();
    request.wavelengths_nm = *nm;
  }
  std::string path = f.db;
  if (!f.job.empty()) {
    absl::StatusOr<std::string> fetched = FetchJobDatabase(f.coordinator, f.job);
    if (!fetched.ok()) return fetched.status();
    path = *fetched;
  }
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  }
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> query =
      storage::BrdfQuery::Create(db->sphere);
  if (!query.ok()) return query.status();
  absl::StatusOr<plot::PlotData> data =
      plot::ComputePlotData(**query, db->material, db->plan, request);
  if (absl::IsOutOfRange(data.status())) {
    return absl::OutOfRangeError(
        absl::StrCat("--theta ", f.theta, " --phi ", f.phi, ": ", data.status().message()));
  }
  if (!data.ok()) return data.status();
  if (absl::Status s = plot::DrawPlot(*data, width, height, f.out); !s.ok()) return s;
  if (f.json) {
    std::printf("%s\n",
                PlotJson(*data, plot::ComputeLayout(*data, width, height), path, f.out).c_str());
  } else {
    std::printf("wrote %s (%dx%d)\n", f.out.c_str(), width, height);
  }
  return absl::OkStatus();
}

}  // namespace gonio::client::internal
