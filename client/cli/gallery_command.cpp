// `gonio gallery -o DIR [--quick]`: the paper's Figures 6-13 as pictures (Gondek, Meyer and
// Newman 1994), from the shipped presets computed here (embedded) or on a coordinator, and an
// index.html laying them out with captions naming the material and the plan.
#include <cairo/cairo.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "colour.h"
#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "gonio/client/remote.h"
#include "gonio/proto/plan.h"
#include "gonio/render/image.h"
#include "gonio/render/scenes.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "json_writer.h"
#include "progress.h"
#include "render_command.h"
#include "section.h"

namespace gonio::client::internal {
namespace {

struct GalleryFlags {
  std::string out_dir, coordinator, size, only;
  bool quick = false, tiny = false, quiet = false;
  double noise = 0;  // 0: the mode's
  int threads = 0;
};

// How much work each figure gets. A render is taken to a noise target (issue 30: quality, not
// a sample count): `spp` paths per pixel in the first pass, then more where the noise is.
struct Budget {
  std::string name;
  std::vector<double> thetas;
  uint64_t rays = 0, film_rays = 64;
  int width = 0, height = 0, spp = 0;
  double noise = 0;  // render::RenderOptions::noise_target; 0: `spp` paths and no more
};

Budget BudgetFor(const GalleryFlags& f) {
  // The smooth films send every ray into one direction: a few rays are exact (Figure 10).
  // Noise targets sit below the speckle the modes promise (4% quick, 2% full): speckle is
  // about 0.73 x the noise estimate plus the images' own structure (render::Speckle).
  if (f.tiny) return {"tiny", {0, 60}, 200, 16, 40, 30, 2, 0};
  if (f.quick) return {"quick", {0, 20, 40, 60, 80}, 2000, 64, 320, 240, 8, 0.03};
  return {"full", {0, 10, 20, 30, 40, 50, 60, 70, 80, 89}, 100000, 64, 640, 480, 16, 0.015};
}

// The figures `--only` can name, in the gallery's order.
const std::vector<std::string>& GalleryFigureIds() {
  static const std::vector<std::string> ids = {"6",  "7",  "8",  "9",     "10",
                                               "11", "12", "13", "coated"};
  return ids;
}

proto::SamplingPlan PlanFor(const Budget& b, bool film) {
  proto::SamplingPlan p;
  for (double t : b.thetas) p.add_theta_deg(t);
  p.set_rays(film ? b.film_rays : b.rays);
  p.set_wavelengths(20);  // the paper's twenty wavelength samples
  return proto::WithDefaults(p);
}

std::string PlanText(const proto::SamplingPlan& p) {
  return absl::StrCat("incident theta ", absl::StrJoin(p.theta_deg(), ", "), " deg; ", p.rays(),
                      " rays per direction; ", p.wavelengths(), " bins over ", p.min_nm(), "-",
                      p.max_nm(), " nm");
}

// One picture of figures.json: the PNG and, per panel in the paper's order, the material, its
// plan and (for a rendered figure) the mean CIELAB (D65, the white of Y = 1) of the pixels that
// see that panel's object. A plot or a drawing lists its materials without "lab".
struct Panel {
  std::string material;
  proto::SamplingPlan plan;
  bool has_lab = false;
  Lab lab;
  int pixels = 0;
};
struct FigureRecord {
  std::string id;  // "6" ... "13", or "coated"
  std::string png;
  std::vector<Panel> panels;
  bool rendered = false;
  int width = 0, height = 0, passes = 0;
  double speckle = 0, noise = 0, mean_spp = 0, seconds = 0;
  bool reached_target = false;
};

class Gallery {
 public:
  explicit Gallery(const GalleryFlags& f) : f_(f), budget_(BudgetFor(f)) {}

  absl::Status Run();
  // INVALID_ARGUMENT naming --size, --noise or --only when one is bad; applies them.
  absl::Status Configure();

 private:
  struct Db {
    std::string preset;
    proto::Material material;
    proto::SamplingPlan plan;
    std::shared_ptr<const storage::BrdfQuery> query;
  };
  absl::StatusOr<Db> Compute(const std::string& preset, bool film);
  absl::StatusOr<std::string> ComputeOnCoordinator(const proto::Material& m,
                                                   const proto::SamplingPlan& plan,
                                                   const std::string& path);
  // Renders `scene` into `file` and records it in figures.json as figure `id`, panel k being
  // the objects of material k (k < panels.size()).
  absl::Status RenderFigure(const std::string& id, const std::string& file,
                            const render::Scene& scene, std::vector<Panel> panels);
  bool Wanted(const std::string& id) const {
    return only_.empty() || std::find(only_.begin(), only_.end(), id) != only_.end();
  }
  absl::Status WriteFiguresJson() const;
  absl::Status PlotFigure10(const std::vector<Db>& films, const std::string& file);
  void AddEntry(const std::string& title, const std::string& file, const std::string& caption) {
    entries_.push_back({title, file, caption});
  }
  absl::Status WriteIndex(double seconds) const;

  struct Entry {
    std::string title, file, caption;
  };
  GalleryFlags f_;
  Budget budget_;
  std::vector<std::string> only_;
  std::vector<Entry> entries_;
  std::vector<FigureRecord> figures_;
  int computed_ = 0;
};

absl::Status Gallery::Configure() {
  if (!f_.size.empty()) {
    if (absl::Status s = ParseSize(f_.size, &budget_.width, &budget_.height); !s.ok()) return s;
  }
  if (f_.noise < 0 || !std::isfinite(f_.noise)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--noise: must be a positive fraction (e.g. 0.02 for 2%), got ", f_.noise));
  }
  if (f_.noise > 0) budget_.noise = f_.noise;
  if (!f_.only.empty()) {
    const std::vector<std::string>& known = GalleryFigureIds();
    for (absl::string_view part : absl::StrSplit(f_.only, ',', absl::SkipEmpty())) {
      const std::string id(absl::StripAsciiWhitespace(part));
      if (std::find(known.begin(), known.end(), id) == known.end()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--only: unknown figure '", id, "' (known: ", absl::StrJoin(known, ","), ")"));
      }
      only_.push_back(id);
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> Gallery::ComputeOnCoordinator(const proto::Material& m,
                                                          const proto::SamplingPlan& plan,
                                                          const std::string& path) {
  std::shared_ptr<grpc::Channel> channel = MakeChannel(f_.coordinator);
  auto jobs = proto::JobService::NewStub(channel);
  proto::SubmitRequest request;
  *request.mutable_material() = m;
  *request.mutable_plan() = plan;
  proto::SubmitResponse response;
  {
    grpc::ClientContext context;
    SetDeadline(context, kCallSeconds);
    if (absl::Status s = FromGrpc(jobs->Submit(&context, request, &response), "submit"); !s.ok()) {
      return s;
    }
  }
  absl::StatusOr<proto::JobStatus> done = WatchJob(*jobs, response.job_id(), {});
  if (!done.ok()) return done.status();
  if (done->state() != proto::SUCCEEDED) {
    return absl::AbortedError(absl::StrCat("job ", response.job_id(), " (", m.name(), ") ",
                                           proto::JobState_Name(done->state()), ": ",
                                           done->error()));
  }
  auto brdf = proto::BrdfService::NewStub(channel);
  absl::StatusOr<DownloadResult> got = DownloadDatabase(*brdf, response.job_id(), path);
  if (!got.ok()) return got.status();
  return path;
}

absl::StatusOr<Gallery::Db> Gallery::Compute(const std::string& preset, bool film) {
  Db db;
  db.preset = preset;
  absl::StatusOr<proto::Material> m = LoadPreset(preset);
  if (!m.ok()) return m.status();
  db.material = *m;
  db.plan = PlanFor(budget_, film);
  const std::string dir = f_.out_dir + "/databases";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string path = absl::StrCat(dir, "/", preset, ".db");
  // A database from an earlier run of the same gallery is reused when its plan is this one.
  absl::StatusOr<storage::BrdfDatabase> read = storage::ReadBrdfDatabase(path);
  const bool reuse = read.ok() && read->plan.SerializeAsString() == db.plan.SerializeAsString() &&
                     read->material.SerializeAsString() == db.material.SerializeAsString();
  ++computed_;
  if (!f_.quiet) {
    std::fprintf(stderr, "gallery: %s %s\n", reuse ? "reusing" : "computing", preset.c_str());
  }
  if (!reuse) {
    if (!f_.coordinator.empty()) {
      if (absl::StatusOr<std::string> p = ComputeOnCoordinator(db.material, db.plan, path);
          !p.ok()) {
        return p.status();
      }
    } else {
      // The job's progress bar on stderr, as `gonio run` draws it (issue 30: the full gallery's
      // iridescent-blue alone was minutes of silence).
      internal::ProgressBar bar(stderr);
      absl::StatusOr<EmbeddedResult> r =
          RunEmbedded(db.material, db.plan, path, f_.threads, [&](const proto::JobStatus& s) {
            if (!f_.quiet) bar.Update(s);
          });
      bar.Finish();
      if (!r.ok()) return r.status();
    }
    read = storage::ReadBrdfDatabase(path);
  }
  if (!read.ok()) return read.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(read->sphere);
  if (!q.ok()) return q.status();
  db.query = *q;
  return db;
}

absl::Status Gallery::RenderFigure(const std::string& id, const std::string& file,
                                   const render::Scene& scene, std::vector<Panel> panels) {
  render::RenderOptions opt;
  opt.width = budget_.width, opt.height = budget_.height, opt.spp = budget_.spp;
  opt.noise_target = budget_.noise;
  opt.seed = 1994;
  opt.threads = f_.threads;
  if (!f_.quiet) {
    opt.progress = RenderProgress(file);
    opt.pass_report = [&](const render::PassReport& r) {
      std::fprintf(stderr, "gallery: %s pass %d: %.1f paths per pixel, noise %.2f%%", file.c_str(),
                   r.pass, r.mean_spp, 100 * r.noise);
      if (r.seconds_left > 0) {
        std::fprintf(stderr, " (target %.2f%%, about %.0f s more)", 100 * budget_.noise,
                     r.seconds_left);
      }
      std::fprintf(stderr, "\n");
    };
  }
  absl::StatusOr<render::RenderedImage> img = render::Render(scene, opt);
  if (!img.ok()) return img.status();
  FigureRecord rec;
  rec.id = id, rec.png = file, rec.rendered = true;
  rec.width = img->width, rec.height = img->height, rec.passes = img->passes;
  rec.speckle = render::Speckle(*img), rec.noise = img->noise;
  rec.mean_spp = double(img->paths) / (double(img->width) * img->height);
  rec.seconds = img->seconds, rec.reached_target = img->reached_target;
  // The mean CIELAB of each panel's pixels: each pixel's XYZ (unclipped, the image's own scale
  // where a white Lambertian facing the light is Y = 1) to L*a*b* against D65 white, averaged.
  absl::StatusOr<std::vector<Xyz>> w = XyzWeightsD65(scene.bins);
  if (!w.ok()) return w.status();
  Xyz white;
  for (const Xyz& x : *w) white.x += x.x, white.y += x.y, white.z += x.z;
  std::vector<Lab> sum(panels.size());
  for (size_t p = 0; p < img->object.size(); ++p) {
    if (img->object[p] < 0) continue;
    const size_t k = size_t(scene.objects[img->object[p]].material);
    if (k >= panels.size()) continue;
    const Lab lab = XyzToLab({img->xyz[3 * p], img->xyz[3 * p + 1], img->xyz[3 * p + 2]}, white);
    sum[k].l += lab.l, sum[k].a += lab.a, sum[k].b += lab.b;
    ++panels[k].pixels;
  }
  for (size_t k = 0; k < panels.size(); ++k) {
    if (panels[k].pixels == 0) continue;
    const double n = panels[k].pixels;
    panels[k].has_lab = true;
    panels[k].lab = {sum[k].l / n, sum[k].a / n, sum[k].b / n};
  }
  rec.panels = std::move(panels);
  if (!f_.quiet) {
    std::fprintf(stderr,
                 "gallery: %s rendered in %.1f s (%dx%d, %.0f paths per pixel, speckle %.2f%%, "
                 "noise %.2f%%)\n",
                 file.c_str(), img->seconds, img->width, img->height, rec.mean_spp,
                 100 * rec.speckle, 100 * rec.noise);
  }
  figures_.push_back(std::move(rec));
  return render::WriteImage(f_.out_dir + "/" + file, {img->width, img->height, img->rgb}, 0);
}

// Figure 10 as a plot (cairo): closed-form curves and simulated points for the two blue films,
// labelled as the paper's figure: the first-order blue film (OT 310.5 nm) solid, the
// second-order blue film (OT 586.5 nm) dashed, both in blue.
absl::Status Gallery::PlotFigure10(const std::vector<Db>& films, const std::string& file) {
  constexpr int kW = 600, kH = 400, kL = 70, kR = 20, kT = 30, kB = 70;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, kW, kH);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const double x0 = 380, x1 = 780, y1 = 0.6;
  auto px = [&](double nm) { return kL + (nm - x0) / (x1 - x0) * (kW - kL - kR); };
  auto py = [&](double r) { return kH - kB - r / y1 * (kH - kT - kB); };
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, kL, kT, kW - kL - kR, kH - kT - kB);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  for (int nm = 400; nm <= 780; nm += 50) {
    cairo_move_to(cr, px(nm) - 10, kH - kB + 15);
    cairo_show_text(cr, absl::StrCat(nm).c_str());
  }
  for (int k = 0; k <= 6; ++k) {
    cairo_move_to(cr, kL - 28, py(0.1 * k) + 4);
    cairo_show_text(cr, absl::StrFormat("%.1f", 0.1 * k).c_str());
  }
  cairo_move_to(cr, kW / 2 - 40, kH - kB + 32);
  cairo_show_text(cr, "wavelength (nm)");
  // The y axis: rotated, centred on the plot.
  cairo_save(cr);
  cairo_move_to(cr, 20, kT + (kH - kT - kB) / 2 + 80);
  cairo_rotate(cr, -kPi / 2);
  cairo_show_text(cr, "reflectance at normal incidence");
  cairo_restore(cr);
  cairo_move_to(cr, kL, 20);
  cairo_show_text(cr, "Figure 10: blue films of Figure 9; curves closed form (Airy), dots gonio");
  cairo_move_to(cr, kL, kH - 14);
  cairo_show_text(cr, "OT = optical thickness n d of the film (index n 2.3, thickness d)");
  const char* orders[2] = {"first-order blue", "second-order blue"};
  const double blues[2][3] = {{0.05, 0.15, 0.75}, {0.25, 0.45, 0.95}};
  for (size_t i = 0; i < films.size() && i < 2; ++i) {
    // Airy reflectance of a clear film in air over an index-1 backing at normal incidence (Born
    // and Wolf, Principles of Optics, 1.6.4), monochromatic.
    const proto::Layer& film = films[i].material.layers(0);
    cairo_set_source_rgb(cr, blues[i][0], blues[i][1], blues[i][2]);
    cairo_set_line_width(cr, 1.8);
    const double dash[2] = {7, 4};
    cairo_set_dash(cr, dash, i == 1 ? 2 : 0, 0);
    for (int k = 0; k <= 400; ++k) {
      const double nm = x0 + k, sigma = 1 / nm;
      const double n = film.index(), r01 = (1 - n) / (1 + n);
      const std::complex<double> ph =
          std::polar(1.0, 4 * kPi * film.optical_thickness_nm() * sigma);
      const double r = std::norm((r01 - r01 * ph) / (1.0 - r01 * r01 * ph));
      if (k == 0)
        cairo_move_to(cr, px(nm), py(r));
      else
        cairo_line_to(cr, px(nm), py(r));
    }
    cairo_stroke(cr);
    absl::StatusOr<storage::Albedo> a = films[i].query->AlbedoAt(Vec3(0, 0, 1));
    if (!a.ok()) return a.status();
    for (size_t b = 0; b < a->wavelength_nm.size(); ++b) {
      cairo_arc(cr, px(a->wavelength_nm[b]), py(a->reflectance[b]), 3.5, 0, 2 * kPi);
      cairo_fill(cr);
    }
    // Legend: a line sample in the curve's style, then its label.
    const double ly = kT + 18 + 18 * i, lx = kW - kR - 275;
    cairo_move_to(cr, lx, ly - 4);
    cairo_line_to(cr, lx + 28, ly - 4);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_move_to(cr, lx + 36, ly);
    cairo_show_text(
        cr, absl::StrCat(orders[i], " film, OT ", film.optical_thickness_nm(), " nm").c_str());
  }
  cairo_destroy(cr);
  const cairo_status_t st = cairo_surface_write_to_png(surface, (f_.out_dir + "/" + file).c_str());
  cairo_surface_destroy(surface);
  if (st != CAIRO_STATUS_SUCCESS) {
    return absl::InternalError(absl::StrCat(file, ": cairo: ", cairo_status_to_string(st)));
  }
  return absl::OkStatus();
}

std::string Html(const std::string& s) {
  return absl::StrReplaceAll(s, {{"&", "&amp;"}, {"<", "&lt;"}, {">", "&gt;"}});
}

absl::Status Gallery::WriteIndex(double seconds) const {
  std::ofstream out(f_.out_dir + "/index.html");
  out << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>gonio gallery</title>\n"
         "<style>body{font-family:sans-serif;max-width:1000px;margin:auto;background:#f4f4f4}"
         "figure{background:#fff;padding:12px;margin:16px 0}img{max-width:100%}"
         "figcaption{font-size:14px;color:#333}</style></head><body>\n"
         "<h1>gonio gallery: Gondek, Meyer and Newman (1994), Figures 6-13</h1>\n<p>"
      << Html(absl::StrCat(
             budget_.name, " gallery: ", budget_.width, "x", budget_.height, " pixels, ",
             budget_.noise > 0
                 ? absl::StrFormat("rendered to a noise estimate of %.1f%%", 100 * budget_.noise)
                 : absl::StrCat(budget_.spp, " paths per pixel"),
             "; computed in ", int(seconds + 0.5),
             " s. figures.json holds each panel's material, plan and mean "
             "CIELAB."))
      << "</p>\n";
  for (const Entry& e : entries_) {
    out << "<figure><h2>" << Html(e.title) << "</h2><img src=\"" << Html(e.file) << "\" alt=\""
        << Html(e.title) << "\"><figcaption>" << Html(e.caption) << "</figcaption></figure>\n";
  }
  out << "</body></html>\n";
  out.close();
  if (!out) return absl::InternalError(f_.out_dir + "/index.html: write failed");
  return absl::OkStatus();
}

std::string Describe(const std::vector<std::string>& presets, const proto::SamplingPlan& plan) {
  std::vector<std::string> names;
  for (const std::string& p : presets) {
    absl::StatusOr<proto::Material> m = LoadPreset(p);
    names.push_back(m.ok() ? absl::StrCat(p, " (", m->description(), ")") : p);
  }
  return absl::StrCat("Materials: ", absl::StrJoin(names, "; "), ". Plan: ", PlanText(plan), ".");
}

absl::Status Gallery::WriteFiguresJson() const {
  std::vector<std::string> figures;
  for (const FigureRecord& f : figures_) {
    std::vector<std::string> panels;
    for (const Panel& p : f.panels) {
      JsonObject plan;
      plan.Numbers("theta_deg", {p.plan.theta_deg().begin(), p.plan.theta_deg().end()})
          .Integer("rays", int64_t(p.plan.rays()))
          .Integer("wavelengths", int64_t(p.plan.wavelengths()))
          .Number("min_nm", p.plan.min_nm())
          .Number("max_nm", p.plan.max_nm())
          .Integer("seed", int64_t(p.plan.seed()));
      JsonObject o;
      o.String("material", p.material).Raw("plan", plan.str());
      if (p.has_lab) {
        o.Numbers("lab", {p.lab.l, p.lab.a, p.lab.b}).Number("chroma", p.lab.Chroma());
        o.Integer("pixels", p.pixels);
      }
      panels.push_back(o.str());
    }
    JsonObject o;
    int number = 0;
    if (absl::SimpleAtoi(f.id, &number)) {
      o.Integer("figure", number);
    } else {
      o.Raw("figure", "null");
    }
    o.String("id", f.id).String("png", f.png).Raw("panels", JsonArray(panels));
    if (f.rendered) {
      o.Integer("width", f.width)
          .Integer("height", f.height)
          .Number("speckle", f.speckle)
          .Number("noise", f.noise)
          .Number("noise_target", budget_.noise)
          .Bool("reached_target", f.reached_target)
          .Number("mean_spp", f.mean_spp)
          .Integer("passes", f.passes)
          .Number("seconds", f.seconds);
    }
    for (const Entry& e : entries_) {
      if (e.file == f.png) o.String("caption", e.caption);
    }
    figures.push_back(o.str());
  }
  JsonObject top;
  top.String("gallery", budget_.name)
      .Integer("width", budget_.width)
      .Integer("height", budget_.height)
      .Raw("figures", JsonArray(figures));
  std::ofstream out(f_.out_dir + "/figures.json");
  out << top.str() << "\n";
  out.close();
  if (!out) return absl::InternalError(f_.out_dir + "/figures.json: write failed");
  return absl::OkStatus();
}

// "C*ab 41.2, 39.0, ..." of a rendered figure's panels.
std::string Chromas(const FigureRecord& f) {
  std::vector<std::string> c;
  for (const Panel& p : f.panels) c.push_back(absl::StrFormat("%.1f", p.lab.Chroma()));
  return absl::StrJoin(c, ", ");
}

absl::Status Gallery::Run() {
  if (absl::Status s = Configure(); !s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  std::filesystem::create_directories(f_.out_dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(f_.out_dir, ": ", ec.message()));
  const proto::SamplingPlan paint_plan = PlanFor(budget_, false);
  const proto::SamplingPlan film_plan = PlanFor(budget_, true);
  if (!f_.quiet) {
    std::fprintf(
        stderr, "gallery: %s mode, %dx%d pixels, %s; %s\n", budget_.name.c_str(), budget_.width,
        budget_.height,
        budget_.noise > 0
            ? absl::StrFormat("rendered to a noise estimate of %.1f%%", 100 * budget_.noise).c_str()
            : absl::StrCat(budget_.spp, " paths per pixel").c_str(),
        budget_.name == "full"    ? "hours on two cores (the presets at 100,000 rays per "
                                    "direction); each render prints its time left after its "
                                    "first pass"
        : budget_.name == "quick" ? "about 4 minutes of CPU: 2-3 minutes on two idle cores"
                                  : "seconds");
  }

  std::vector<Db> dbs;
  auto compute_all = [&](const std::vector<std::string>& presets, bool film) -> absl::Status {
    dbs.clear();
    for (const std::string& p : presets) {
      absl::StatusOr<Db> db = Compute(p, film);
      if (!db.ok()) return db.status();
      dbs.push_back(*std::move(db));
    }
    return absl::OkStatus();
  };
  auto materials = [&] {
    std::vector<std::shared_ptr<const render::Bsdf>> m;
    for (const Db& d : dbs) m.push_back(std::make_shared<render::DatabaseBsdf>(d.query));
    return m;
  };
  auto panels = [&] {
    std::vector<Panel> out;
    for (const Db& d : dbs) out.push_back({d.preset, d.plan, false, {}, 0});
    return out;
  };
  auto bins = [&] { return render::BinsOf(*dbs[0].query); };

  // Figure 6: roughness series.
  const std::vector<std::string> rough = {"paint-rough-0", "paint-rough-1.5", "paint-rough-3",
                                          "paint-rough-6"};
  if (Wanted("6")) {
    if (absl::Status s = compute_all(rough, false); !s.ok()) return s;
    if (absl::Status s =
            RenderFigure("6", "fig6.png", render::Figure6Layout(materials(), bins()), panels());
        !s.ok()) {
      return s;
    }
    const FigureRecord& f = figures_.back();
    const double c0 = f.panels[0].lab.Chroma(), c6 = f.panels[3].lab.Chroma();
    // Honest about the size of the effect (issue 30): the paper's picture shows a clear loss of
    // saturation; what these databases give is measured and said, never tuned.
    const double drop = c0 > 0 ? (c0 - c6) / c0 : 0.0;
    std::string verdict;
    if (c6 < c0) {
      verdict = absl::StrFormat(
          "the roughest torus is %.1f C*ab units (%.0f%%) less saturated than the smooth one",
          c0 - c6, 100 * drop);
      if (drop < 0.15) {
        verdict += absl::StrFormat(
            " -- a smaller effect than the paper's picture shows: here the roughness mostly "
            "spreads the window's reflection (L* %.1f smooth, %.1f roughest) rather than "
            "washing out the blue",
            f.panels[0].lab.l, f.panels[3].lab.l);
      }
    } else {
      verdict = absl::StrFormat(
          "the physics gives no decrease here: the roughest torus is %.1f C*ab units more "
          "saturated than the smooth one, where the paper's picture shows a clear decrease",
          c6 - c0);
    }
    AddEntry("Figure 6: increasing surface roughness", "fig6.png",
             absl::StrCat(
                 "Four tori of a blue pigment paint, apart, lit by one four-paned window in a dark "
                 "room, as in the paper; the top's RMS height grows from 0 (top left) through 1.5 "
                 "and 3 to 6 um (bottom right), so the window's sharp reflection spreads into a "
                 "broad white sheen over the body colour. Measured mean chroma C*ab of the "
                 "tori's pixels (CIELAB, D65): ",
                 Chromas(f), "; ", verdict, ". ", Describe(rough, paint_plan)));
  }

  // Figure 7: particle size series.
  const std::vector<std::string> particles = {"paint-particle-80", "paint-particle-40",
                                              "paint-particle-20", "paint-particle-10"};
  if (Wanted("7")) {
    if (absl::Status s = compute_all(particles, false); !s.ok()) return s;
    if (absl::Status s =
            RenderFigure("7", "fig7.png", render::Figure6Layout(materials(), bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Figure 7: decreasing particle size", "fig7.png",
             absl::StrCat("Four tori of a red pigment paint whose microstructure is scaled down: "
                          "pigment spheres of 80, 40, 20 and 10 um (reading order), under the "
                          "window of Figure 6. Absorption falls relative to scattering, and the "
                          "colour desaturates in steps: measured mean chroma C*ab ",
                          Chromas(figures_.back()), ". ", Describe(particles, paint_plan)));
  }

  // Figure 8: sunglasses, reflection and transmission.
  if (Wanted("8")) {
    if (absl::Status s = compute_all({"sunglasses"}, false); !s.ok()) return s;
    if (absl::Status s = RenderFigure("8", "fig8.png",
                                      render::SunglassesLayout(materials()[0], bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Figure 8: sunglasses with a thin-film coating", "fig8.png",
             "A pair of thin curved lenses in front of a patterned environment: the pattern is "
             "seen through the lenses by their BTDF, and the window light behind the camera "
             "by the coating's reflection. " +
                 Describe({"sunglasses"}, paint_plan));
  }

  // Figures 9 and 10: the eight films.
  const std::vector<std::string> films = {"thin-film-218.5", "thin-film-264.5", "thin-film-310.5",
                                          "thin-film-345.0", "thin-film-448.5", "thin-film-517.5",
                                          "thin-film-586.5", "thin-film-667.0"};
  if (Wanted("9") || Wanted("10")) {
    if (absl::Status s = compute_all(films, true); !s.ok()) return s;
  }
  if (Wanted("9")) {
    if (absl::Status s =
            RenderFigure("9", "fig9.png", render::Figure9Layout(materials(), bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Figure 9: thin films, two orders of interference colours", "fig9.png",
             "Eight spheres of a clear film of index 2.3 over black under two window lights; "
             "optical thickness 218.5, 264.5, 310.5 and 345 nm (top row) and 448.5, 517.5, 586.5 "
             "and 667 nm (bottom row). The colour shifts from the centre (normal view) to the "
             "rim (oblique). " +
                 Describe(films, film_plan));
  }
  if (Wanted("10")) {
    if (absl::Status s = PlotFigure10({dbs[2], dbs[6]}, "fig10.png"); !s.ok()) return s;
    FigureRecord rec;  // a plot: its materials and plans, no CIELAB
    rec.id = "10", rec.png = "fig10.png";
    rec.panels = {{dbs[2].preset, dbs[2].plan, false, {}, 0},
                  {dbs[6].preset, dbs[6].plan, false, {}, 0}};
    figures_.push_back(std::move(rec));
    AddEntry("Figure 10: reflectance of the blue films", "fig10.png",
             "Normal-incidence reflectance of the first- and second-order blue films (optical "
             "thickness OT = n d 310.5 and 586.5 nm, Figure 9's third column): curves the "
             "closed-form Airy reflectance, dots gonio's simulation per bin. " +
                 Describe({"thin-film-310.5", "thin-film-586.5"}, film_plan));
  }

  // Figure 11: the microstructure of the interference paint of Figure 12 (the paper: "Figure 11
  // shows the geometry of the modeled surface structure"), a to-scale cross-section drawn from
  // the worker's own placement (client/section, `gonio section iridescent-blue`).
  if (Wanted("11")) {
    absl::StatusOr<proto::Material> m = LoadPreset("iridescent-blue");
    if (!m.ok()) return m.status();
    if (absl::Status s = section::Draw(*m, section::Options{}, f_.out_dir + "/fig11.png");
        !s.ok()) {
      return s;
    }
    FigureRecord rec;  // a drawing: its material, no plan traced and no CIELAB
    rec.id = "11", rec.png = "fig11.png";
    rec.panels = {{"iridescent-blue", proto::SamplingPlan(), false, {}, 0}};
    figures_.push_back(std::move(rec));
    AddEntry("Figure 11: microstructure of the interference paint", "fig11.png",
             "A to-scale cross-section of Figure 12's paint as gonio traces it: TiO2-coated mica "
             "platelets (coating n 2.3, optical thickness 310 nm each face; mica n 1.58, 10-300 "
             "nm; 20 um wide) placed and tilted slightly out of parallel in a 30 um matrix of "
             "index 1.3 over a black backing, cut through the middle of the 400 um tile; the "
             "inset magnifies one platelet's films. The positions are the worker's own, from the "
             "material's seed.");
  }

  // Figure 12: the iridescent blue teapot.
  if (Wanted("12")) {
    if (absl::Status s = compute_all({"iridescent-blue"}, false); !s.ok()) return s;
    if (absl::Status s =
            RenderFigure("12", "fig12.png", render::TeapotLayout(materials()[0], bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Figure 12: iridescent blue paint on a teapot", "fig12.png",
             "The Utah teapot in an interference paint: TiO2-coated mica platelets (coating "
             "optical thickness 310 nm, mica 10-300 nm, 20 um wide, tilted slightly out of "
             "parallel) in a matrix of index 1.3 (Figure 11's microstructure), on a neutral grey "
             "floor in a neutral studio with a window light. " +
                 Describe({"iridescent-blue"}, paint_plan));
  }

  // Figure 13: the pearl.
  if (Wanted("13")) {
    if (absl::Status s = compute_all({"pearl"}, false); !s.ok()) return s;
    if (absl::Status s =
            RenderFigure("13", "fig13.png", render::PearlLayout(materials()[0], bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Figure 13: an artificial pearl", "fig13.png",
             "A sphere of pearlescent paint: platelets with a 122 nm TiO2 coating in a matrix of "
             "index 1.1, for a lustrous directional-diffuse reflection with little specular; on a "
             "neutral grey floor in a neutral studio (a soft overhead light over a dark surround) "
             "with a window light. " +
                 Describe({"pearl"}, paint_plan));
  }

  // Beyond the paper: coated systems (issue 25), a film or clear coat over what scatters.
  const std::vector<std::string> coated = {"clearcoat-paint", "pearl-3coat", "ar-coated-matte",
                                           "film-on-lambertian"};
  // Not in --quick unless asked for: the paper's figures come first, and these four are the
  // slowest to converge (about a third of the quick gallery's time on their own).
  if (only_.empty() ? budget_.name != "quick" : Wanted("coated")) {
    if (absl::Status s = compute_all(coated, false); !s.ok()) return s;
    if (absl::Status s = RenderFigure("coated", "coated.png",
                                      render::Figure6Layout(materials(), bins()), panels());
        !s.ok()) {
      return s;
    }
    AddEntry("Coated systems (beyond the paper)", "coated.png",
             "Four tori of coated systems, each flat coherent stack traced as one optical element: "
             "the Figure 6 blue paint under a 40 um clear coat (top left), a three-coat pearl -- "
             "the Figure 13 platelets between a clear coat and a white base (top right), matte "
             "glass with a quarter-wave MgF2 anti-reflection film (bottom left), and the 310.5 nm "
             "blue film on a spacer over a grey diffuse backing (bottom right), whose interference "
             "colour sits on the diffuse light. " +
                 Describe(coated, paint_plan));
  }

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (absl::Status s = WriteIndex(seconds); !s.ok()) return s;
  if (absl::Status s = WriteFiguresJson(); !s.ok()) return s;
  std::printf("wrote %s/index.html and figures.json (%zu figures, %s gallery, %.0f s)\n",
              f_.out_dir.c_str(), entries_.size(), budget_.name.c_str(), seconds);
  return absl::OkStatus();
}

}  // namespace

void AddGalleryCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<GalleryFlags>();
  CLI::App* cmd = app->add_subcommand(
      "gallery",
      "the paper's Figures 6-13 as pictures, an index.html and figures.json (computes the "
      "presets)");
  cmd->add_option("-o,--out", f->out_dir, "directory to write")->required();
  cmd->add_flag("--quick", f->quick,
                "the paper's figures at 320x240 to a 3% noise estimate (at most 4% speckle) from "
                "presets at 2,000 rays per direction: about 4 minutes of CPU, 2-3 minutes on two "
                "idle cores; without the coated systems unless --only names them (default: "
                "640x480 to 1.5%, 100,000 rays, hours)");
  cmd->add_flag("--tiny", f->tiny, "the smallest gallery that still makes every figure (tests)");
  cmd->add_option("--size", f->size, "picture size (default 640x480, --quick 320x240)")
      ->type_name("WxH");
  cmd->add_option("--noise", f->noise,
                  "render each picture until its noise estimate is at most this fraction "
                  "(default 0.015, --quick 0.03)")
      ->type_name("TARGET");
  cmd->add_option(
         "--only", f->only,
         "only these figures, e.g. 6,9 (known: " + absl::StrJoin(GalleryFigureIds(), ",") + ")")
      ->type_name("LIST");
  cmd->add_option("--coordinator", f->coordinator,
                  "compute the presets on this coordinator (default: embedded, in this process)")
      ->type_name("ADDR");
  cmd->add_option("--threads", f->threads, "threads (default: all)")->type_name("N");
  cmd->add_flag("-q,--quiet", f->quiet, "no progress");
  cmd->footer("Example:\n  gonio gallery --quick -o gallery && xdg-open gallery/index.html");
  cmd->callback([f, select] { select([f] { return Gallery(*f).Run(); }); });
}

}  // namespace gonio::client::internal
