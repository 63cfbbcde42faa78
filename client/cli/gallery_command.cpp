// `gonio gallery -o DIR [--quick]`: the paper's Figures 6-13 as pictures (Gondek, Meyer and
// Newman 1994), from the shipped presets computed here (embedded) or on a coordinator, and an
// index.html laying them out with captions naming the material and the plan.
#include <cairo/cairo.h>

#include <chrono>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "gonio/client/embedded.h"
#include "gonio/client/presets.h"
#include "gonio/client/remote.h"
#include "gonio/proto/plan.h"
#include "gonio/render/image.h"
#include "gonio/render/scenes.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "progress.h"
#include "render_command.h"

namespace gonio::client::internal {
namespace {

struct GalleryFlags {
  std::string out_dir, coordinator;
  bool quick = false, tiny = false, quiet = false;
  int threads = 0;
};

// How much work each figure gets.
struct Budget {
  std::string name;
  std::vector<double> thetas;
  uint64_t rays = 0, film_rays = 64;
  int width = 0, height = 0, spp = 0;
};

Budget BudgetFor(const GalleryFlags& f) {
  // The smooth films send every ray into one direction: a few rays are exact (Figure 10).
  if (f.tiny) return {"tiny", {0, 60}, 200, 16, 40, 30, 2};
  if (f.quick) return {"quick", {0, 20, 40, 60, 80}, 2000, 64, 160, 120, 8};
  return {"full", {0, 10, 20, 30, 40, 50, 60, 70, 80, 89}, 100000, 64, 640, 480, 256};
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

class Gallery {
 public:
  explicit Gallery(const GalleryFlags& f) : f_(f), budget_(BudgetFor(f)) {}

  absl::Status Run();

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
  absl::Status RenderFigure(const std::string& file, const render::Scene& scene, double exposure);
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
  std::vector<Entry> entries_;
  int computed_ = 0;
};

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

absl::Status Gallery::RenderFigure(const std::string& file, const render::Scene& scene,
                                   double exposure) {
  render::RenderOptions opt;
  opt.width = budget_.width, opt.height = budget_.height, opt.spp = budget_.spp;
  opt.seed = 1994;
  opt.threads = f_.threads;
  if (!f_.quiet) opt.progress = RenderProgress(file);
  absl::StatusOr<render::RenderedImage> img = render::Render(scene, opt);
  if (!img.ok()) return img.status();
  if (!f_.quiet) {
    std::fprintf(stderr, "gallery: %s rendered in %.1f s\n", file.c_str(), img->seconds);
  }
  return render::WriteImage(f_.out_dir + "/" + file, {img->width, img->height, img->rgb}, exposure);
}

// Figure 10 as a plot (cairo): closed-form curves and simulated points for the blue films.
absl::Status Gallery::PlotFigure10(const std::vector<Db>& films, const std::string& file) {
  constexpr int kW = 560, kH = 380, kL = 60, kR = 20, kT = 30, kB = 50;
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
    cairo_move_to(cr, 20, py(0.1 * k) + 4);
    cairo_show_text(cr, absl::StrFormat("%.1f", 0.1 * k).c_str());
  }
  cairo_move_to(cr, kW / 2 - 40, kH - 12);
  cairo_show_text(cr, "wavelength (nm)");
  cairo_move_to(cr, kL, 20);
  cairo_show_text(cr, "normal-incidence reflectance: curves closed form, dots gonio");
  const double colours[2][3] = {{0.1, 0.2, 0.8}, {0.8, 0.2, 0.1}};
  for (size_t i = 0; i < films.size() && i < 2; ++i) {
    // Airy reflectance of a clear film in air over an index-1 backing at normal incidence (Born
    // and Wolf, Principles of Optics, 1.6.4), monochromatic.
    const proto::Layer& film = films[i].material.layers(0);
    cairo_set_source_rgb(cr, colours[i][0], colours[i][1], colours[i][2]);
    cairo_set_line_width(cr, 1.5);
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
    cairo_move_to(cr, kW - kR - 170, kT + 20 + 16 * i);
    cairo_show_text(cr, absl::StrCat("OT ", film.optical_thickness_nm(), " nm").c_str());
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
      << Html(absl::StrCat(budget_.name, " gallery: ", budget_.width, "x", budget_.height,
                           " pixels, ", budget_.spp, " paths per pixel; computed in ",
                           int(seconds + 0.5), " s"))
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

absl::Status Gallery::Run() {
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  std::filesystem::create_directories(f_.out_dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(f_.out_dir, ": ", ec.message()));
  const proto::SamplingPlan paint_plan = PlanFor(budget_, false);
  const proto::SamplingPlan film_plan = PlanFor(budget_, true);

  auto compute_all = [&](const std::vector<std::string>& presets, bool film,
                         std::vector<Db>* out) -> absl::Status {
    for (const std::string& p : presets) {
      absl::StatusOr<Db> db = Compute(p, film);
      if (!db.ok()) return db.status();
      out->push_back(*std::move(db));
    }
    return absl::OkStatus();
  };
  auto materials = [](const std::vector<Db>& dbs) {
    std::vector<std::shared_ptr<const render::Bsdf>> m;
    for (const Db& d : dbs) m.push_back(std::make_shared<render::DatabaseBsdf>(d.query));
    return m;
  };

  // Figure 6: roughness series.
  const std::vector<std::string> rough = {"paint-rough-0", "paint-rough-1.5", "paint-rough-3",
                                          "paint-rough-6"};
  std::vector<Db> dbs;
  if (absl::Status s = compute_all(rough, false, &dbs); !s.ok()) return s;
  const std::vector<proto::WavelengthBin> bins = render::BinsOf(*dbs[0].query);
  if (absl::Status s = RenderFigure("fig6.png", render::Figure6Layout(materials(dbs), bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figure 6: increasing surface roughness", "fig6.png",
           "Four tori of a blue pigment paint under a four-paned window light; the top's RMS "
           "height grows from 0 (top left) through 1.5 and 3 to 6 um (bottom right), so the "
           "highlight goes from glossy to diffuse and the colour desaturates. " +
               Describe(rough, paint_plan));

  // Figure 7: particle size series.
  const std::vector<std::string> particles = {"paint-particle-80", "paint-particle-40",
                                              "paint-particle-20", "paint-particle-10"};
  dbs.clear();
  if (absl::Status s = compute_all(particles, false, &dbs); !s.ok()) return s;
  if (absl::Status s = RenderFigure("fig7.png", render::Figure6Layout(materials(dbs), bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figure 7: decreasing particle size", "fig7.png",
           "Four tori of a red pigment paint whose microstructure is scaled down: pigment spheres "
           "of 80, 40, 20 and 10 um (reading order). Absorption falls relative to scattering, "
           "and the colour desaturates in steps. " +
               Describe(particles, paint_plan));

  // Figure 8: sunglasses, reflection and transmission.
  dbs.clear();
  if (absl::Status s = compute_all({"sunglasses"}, false, &dbs); !s.ok()) return s;
  if (absl::Status s =
          RenderFigure("fig8.png", render::SunglassesLayout(materials(dbs)[0], bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figure 8: sunglasses with a thin-film coating", "fig8.png",
           "A pair of thin curved lenses in front of a patterned environment: the pattern is "
           "seen through the lenses by their BTDF, and the window light behind the camera "
           "by the coating's reflection. " +
               Describe({"sunglasses"}, paint_plan));

  // Figures 9 and 10: the eight films.
  const std::vector<std::string> films = {"thin-film-218.5", "thin-film-264.5", "thin-film-310.5",
                                          "thin-film-345.0", "thin-film-448.5", "thin-film-517.5",
                                          "thin-film-586.5", "thin-film-667.0"};
  dbs.clear();
  if (absl::Status s = compute_all(films, true, &dbs); !s.ok()) return s;
  if (absl::Status s = RenderFigure("fig9.png", render::Figure9Layout(materials(dbs), bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figure 9: thin films, two orders of interference colours", "fig9.png",
           "Eight spheres of a clear film of index 2.3 over black under two window lights; "
           "optical thickness 218.5, 264.5, 310.5 and 345 nm (top row) and 448.5, 517.5, 586.5 "
           "and 667 nm (bottom row). The colour shifts from the centre (normal view) to the "
           "rim (oblique). " +
               Describe(films, film_plan));
  if (absl::Status s = PlotFigure10({dbs[2], dbs[6]}, "fig10.png"); !s.ok()) return s;
  AddEntry("Figure 10: reflectance of the blue films", "fig10.png",
           "Normal-incidence reflectance of the first- and second-order blue films (optical "
           "thickness 310.5 and 586.5 nm, Figure 9's third column): curves the closed-form "
           "Airy reflectance, dots gonio's simulation per bin. " +
               Describe({"thin-film-310.5", "thin-film-586.5"}, film_plan));

  // Figures 11-12: the iridescent blue teapot.
  dbs.clear();
  if (absl::Status s = compute_all({"iridescent-blue"}, false, &dbs); !s.ok()) return s;
  if (absl::Status s = RenderFigure("fig12.png", render::TeapotLayout(materials(dbs)[0], bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figures 11-12: iridescent blue paint on a teapot", "fig12.png",
           "The Utah teapot in an interference paint: TiO2-coated mica platelets (coating "
           "optical thickness 310 nm, mica 10-300 nm, 20 um wide, tilted slightly out of "
           "parallel) in a matrix of index 1.3 (Figure 11's microstructure). " +
               Describe({"iridescent-blue"}, paint_plan));

  // Figure 13: the pearl.
  dbs.clear();
  if (absl::Status s = compute_all({"pearl"}, false, &dbs); !s.ok()) return s;
  if (absl::Status s = RenderFigure("fig13.png", render::PearlLayout(materials(dbs)[0], bins), 0);
      !s.ok()) {
    return s;
  }
  AddEntry("Figure 13: an artificial pearl", "fig13.png",
           "A sphere of pearlescent paint: platelets with a 122 nm TiO2 coating in a matrix of "
           "index 1.1, for a lustrous directional-diffuse reflection with little specular. " +
               Describe({"pearl"}, paint_plan));

  // Beyond the paper: coated systems (issue 25), a film or clear coat over what scatters.
  const std::vector<std::string> coated = {"clearcoat-paint", "pearl-3coat", "ar-coated-matte",
                                           "film-on-lambertian"};
  dbs.clear();
  if (absl::Status s = compute_all(coated, false, &dbs); !s.ok()) return s;
  if (absl::Status s = RenderFigure("coated.png", render::Figure6Layout(materials(dbs), bins), 0);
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

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (absl::Status s = WriteIndex(seconds); !s.ok()) return s;
  std::printf("wrote %s/index.html (%zu figures, %s gallery, %.0f s)\n", f_.out_dir.c_str(),
              entries_.size(), budget_.name.c_str(), seconds);
  return absl::OkStatus();
}

}  // namespace

void AddGalleryCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<GalleryFlags>();
  CLI::App* cmd = app->add_subcommand(
      "gallery", "the paper's Figures 6-13 as pictures and an index.html (computes the presets)");
  cmd->add_option("-o,--out", f->out_dir, "directory to write")->required();
  cmd->add_flag("--quick", f->quick,
                "small images, few rays and samples (under a minute on two cores)");
  cmd->add_flag("--tiny", f->tiny, "the smallest gallery that still makes every figure (tests)");
  cmd->add_option("--coordinator", f->coordinator,
                  "compute the presets on this coordinator (default: embedded, in this process)")
      ->type_name("ADDR");
  cmd->add_option("--threads", f->threads, "threads (default: all)")->type_name("N");
  cmd->add_flag("-q,--quiet", f->quiet, "no progress");
  cmd->footer("Example:\n  gonio gallery --quick -o gallery && xdg-open gallery/index.html");
  cmd->callback([f, select] { select([f] { return Gallery(*f).Run(); }); });
}

}  // namespace gonio::client::internal
