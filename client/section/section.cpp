// Drawing a material's cross-section with cairo: one drawing function on a cairo_t, given an
// image surface (written as PNG) or an SVG surface. Positions from worker::Microstructure.
#include "section.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "colour.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/microstructure.h"

namespace gonio::client::section {
namespace {

constexpr const char* kFont = "DejaVu Sans";
constexpr double kTitleH = 58, kMargin = 16, kLabelW = 470, kFootH = 64;
// The inset that magnifies one cut platelet's coating / mica / coating (materials with them).
constexpr double kInsetW = 490, kInsetH = 120, kInsetGap = 30;

bool HasPlatelets(const proto::Material& m) {
  for (const proto::Layer& l : m.layers()) {
    if (l.has_platelets()) return true;
  }
  return false;
}

std::string G(double v) { return absl::StrFormat("%.4g", v); }

// The window and the vertical extent of the picture, from the built geometry.
absl::StatusOr<Layout> LayoutFor(const proto::Material& m, const worker::Microstructure& g,
                                 const Options& o) {
  Layout L;
  L.tile_um = g.tile_width_um();
  const double w = L.tile_um;
  L.cut_y_um = std::isnan(o.cut_y_um) ? 0.5 * w : o.cut_y_um;
  if (!(L.cut_y_um >= 0 && L.cut_y_um <= w)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--y-um: the cut must lie in the tile [0, ", w, "] um, got ", L.cut_y_um));
  }
  if (o.width_px < 100 || o.width_px > 8192) {
    return absl::InvalidArgumentError(
        absl::StrCat("--width: must be in [100, 8192] pixels, got ", o.width_px));
  }
  const int last = g.boundary_count() - 1;
  // Highest and lowest points of the stack along the cut.
  double top = 0, bottom = g.BoundaryMeanZ(last);
  for (int i = 0; i <= 512; ++i) {
    const double x = w * i / 512.0;
    top = std::max(top, g.BoundaryZ(0, x, L.cut_y_um));
    bottom = std::min(bottom, g.BoundaryZ(last, x, L.cut_y_um));
  }
  const double depth = top - bottom;
  if (!(o.depth_um >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--depth-um: must be positive (0: the whole stack), got ", o.depth_um));
  }
  const double shown = o.depth_um > 0 ? std::min(o.depth_um, depth) : depth;
  L.cut_below = shown < depth;
  L.span_um = o.span_um > 0 ? o.span_um : std::min(w, std::max(4.0 * shown, 10.0));
  L.x0_um = o.x0_um;
  if (!(L.x0_um >= 0) || !(L.span_um <= w) || L.x0_um + L.span_um > w * (1 + 1e-12)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--x-um/--span-um: the window [", L.x0_um, ", ", L.x0_um + L.span_um,
                     "] um must lie in the tile [0, ", w, "] um (", m.name(), ")"));
  }
  const double air = std::max(0.15 * shown, 0.04 * L.span_um);
  L.z_top_um = top + air;
  L.z_bottom_um = L.cut_below ? top - shown : bottom - air;
  L.scale = o.width_px / L.span_um;
  L.section_x = kMargin;
  L.section_y = kTitleH + kMargin;
  L.section_w = o.width_px;
  L.section_h = (L.z_top_um - L.z_bottom_um) * L.scale;
  L.width = int(std::ceil(L.section_x + L.section_w + kLabelW));
  L.height = int(std::ceil(L.section_y + L.section_h + kFootH +
                           (HasPlatelets(m) ? kInsetH + kInsetGap : 0.0)));
  return L;
}

struct Point {
  double x, z;
};

// The polygon where the plane y = y0 cuts a platelet's box between local heights za and zb
// (Sutherland-Hodgman against its six faces), in (x, z).
std::vector<Point> CutPlatelet(const worker::PlacedPlatelet& p, double y0, double za, double zb) {
  const double reach = std::sqrt(2.0) * p.half_width + std::abs(za) + std::abs(zb) + 1;
  std::vector<Point> poly = {{p.center.x - reach, p.center.z - reach},
                             {p.center.x + reach, p.center.z - reach},
                             {p.center.x + reach, p.center.z + reach},
                             {p.center.x - reach, p.center.z + reach}};
  // Local coordinate along axis a at (x, y0, z): a . ((x, y0, z) - c).
  auto clip = [&](const Vec3& a, double lo, double hi) {
    for (int side = 0; side < 2; ++side) {
      // keep s(x, z) <= 0
      auto s = [&](const Point& q) {
        const double l =
            a.x * (q.x - p.center.x) + a.y * (y0 - p.center.y) + a.z * (q.z - p.center.z);
        return side == 0 ? l - hi : lo - l;
      };
      std::vector<Point> out;
      for (size_t i = 0; i < poly.size(); ++i) {
        const Point &P = poly[i], &Q = poly[(i + 1) % poly.size()];
        const double sp = s(P), sq = s(Q);
        if (sp <= 0) out.push_back(P);
        if ((sp <= 0) != (sq <= 0)) {
          const double t = sp / (sp - sq);
          out.push_back({P.x + t * (Q.x - P.x), P.z + t * (Q.z - P.z)});
        }
      }
      poly = std::move(out);
      if (poly.empty()) return;
    }
  };
  clip(p.u, -p.half_width, p.half_width);
  clip(p.v, -p.half_width, p.half_width);
  clip(p.n, za, zb);
  return poly;
}

double Interp(const proto::Spectrum& s, double nm) {
  const int n = std::min(s.wavelength_nm_size(), s.value_size());
  if (n == 0) return 0;
  if (nm <= s.wavelength_nm(0)) return s.value(0);
  for (int i = 1; i < n; ++i) {
    if (nm <= s.wavelength_nm(i)) {
      const double t =
          (nm - s.wavelength_nm(i - 1)) / (s.wavelength_nm(i) - s.wavelength_nm(i - 1));
      return s.value(i - 1) + t * (s.value(i) - s.value(i - 1));
    }
  }
  return s.value(n - 1);
}

// The colour of white light through `path_um` of an absorbing medium (Bouguer) under D65.
Colour Transmitted(const proto::Spectrum& alpha, double path_um, Colour clear) {
  if (alpha.value_size() == 0) return clear;
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(proto::WithDefaults({}));
  std::vector<double> t;
  for (const proto::WavelengthBin& b : bins)
    t.push_back(std::exp(-Interp(alpha, b.center_nm) * path_um));
  absl::StatusOr<Xyz> xyz = ReflectanceToXyz(bins, t);
  if (!xyz.ok()) return clear;
  const Rgb lin = XyzToLinearSrgb({xyz->x / 100, xyz->y / 100, xyz->z / 100});
  return {SrgbEncode(lin.r), SrgbEncode(lin.g), SrgbEncode(lin.b)};
}

std::string IndexText(const proto::RefractiveIndex& ri, double n) {
  if (ri.has_library()) return absl::StrCat(ri.library(), " (n ", G(n), " at 550 nm)");
  if (ri.form_case() != proto::RefractiveIndex::FORM_NOT_SET) {
    return absl::StrCat("n ", G(n), " at 550 nm");
  }
  return absl::StrCat("n ", G(n));
}

std::string AmountText(bool has_count, uint32_t count, double fraction, const char* what) {
  return has_count ? absl::StrCat(count, " ", what, " per tile")
                   : absl::StrCat(what, " ", G(100 * fraction), "% by volume");
}

class Painter {
 public:
  explicit Painter(cairo_t* cr) : cr_(cr) {}
  void Font(double size, bool bold = false) {
    cairo_select_font_face(cr_, kFont, CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_, size);
  }
  void Text(const std::string& t, double x, double y, double halign = 0) {
    cairo_text_extents_t e;
    cairo_text_extents(cr_, t.c_str(), &e);
    cairo_move_to(cr_, x - halign * e.x_advance, y);
    cairo_show_text(cr_, t.c_str());
  }
  void Colour(const section::Colour& c, double a = 1) {
    cairo_set_source_rgba(cr_, c.r, c.g, c.b, a);
  }
  void Grey(double g) { cairo_set_source_rgb(cr_, g, g, g); }

 private:
  cairo_t* cr_;
};

struct LabelBlock {
  double target_y;  // picture y the leader points at
  std::vector<std::string> lines;
};

void DrawSection(cairo_t* cr, const proto::Material& m, const worker::Microstructure& g,
                 const Layout& L) {
  Painter p(cr);
  auto X = [&](double x) { return L.section_x + (x - L.x0_um) * L.scale; };
  auto Z = [&](double z) { return L.section_y + (L.z_top_um - z) * L.scale; };
  const double y0 = L.cut_y_um, x1 = L.x0_um + L.span_um;
  const int layers = m.layers_size(), last = g.boundary_count() - 1;
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  // Title.
  p.Grey(0.05);
  p.Font(18, true);
  p.Text(absl::StrCat(m.name().empty() ? "(unnamed material)" : m.name(), " \u2014 cross-section"),
         kMargin, kMargin + 18);
  p.Font(11.5);
  p.Grey(0.25);
  p.Text(absl::StrFormat(
             "the plane y = %g \u00b5m of the %g \u00b5m %s tile, x %g\u2013%g \u00b5m; "
             "to scale (%.3g px per \u00b5m)",
             y0, L.tile_um, g.periodic() ? "periodic" : "discard-sided", L.x0_um, x1, L.scale),
         kMargin, kMargin + 38);

  // Columns sampled at half a pixel.
  const int cols = std::max(2, int(std::ceil(2 * L.section_w)) + 1);
  auto profile = [&](int k) {
    std::vector<Point> pts;
    for (int i = 0; i < cols; ++i) {
      const double x = L.x0_um + L.span_um * i / (cols - 1);
      pts.push_back({x, g.BoundaryZ(k, x, y0)});
    }
    return pts;
  };
  std::vector<std::vector<Point>> bounds;
  for (int k = 0; k <= last; ++k) bounds.push_back(profile(k));

  cairo_save(cr);
  cairo_rectangle(cr, L.section_x, L.section_y, L.section_w, L.section_h);
  cairo_clip(cr);
  p.Colour(kAmbientColour);
  cairo_paint(cr);
  // Layers: between their top profile and the next boundary's.
  auto band = [&](const std::vector<Point>& top, const std::vector<Point>* bottom) {
    cairo_new_path(cr);
    for (size_t i = 0; i < top.size(); ++i) cairo_line_to(cr, X(top[i].x), Z(top[i].z));
    if (bottom) {
      for (size_t i = bottom->size(); i-- > 0;) {
        cairo_line_to(cr, X((*bottom)[i].x), Z((*bottom)[i].z));
      }
    } else {
      cairo_line_to(cr, X(x1), Z(L.z_bottom_um) + 1);
      cairo_line_to(cr, X(L.x0_um), Z(L.z_bottom_um) + 1);
    }
    cairo_close_path(cr);
    cairo_fill(cr);
  };
  for (int k = 0; k < layers; ++k) {
    p.Colour(LayerColour(m, k));
    band(bounds[k], &bounds[k + 1]);
  }
  const proto::Backing& back = m.backing();
  Colour backing_colour{0.83, 0.90, 0.95};  // a clear half-space
  if (back.kind() == proto::Backing::BLACK) backing_colour = {0.08, 0.08, 0.08};
  if (back.kind() == proto::Backing::LAMBERTIAN) {
    backing_colour = {0.8, 0.8, 0.8};
    if (back.reflectance().value_size() > 0) {
      const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(proto::WithDefaults({}));
      std::vector<double> r;
      for (const proto::WavelengthBin& b : bins)
        r.push_back(Interp(back.reflectance(), b.center_nm));
      if (absl::StatusOr<Xyz> xyz = ReflectanceToXyz(bins, r); xyz.ok()) {
        const Rgb lin = XyzToLinearSrgb({xyz->x / 100, xyz->y / 100, xyz->z / 100});
        backing_colour = {SrgbEncode(lin.r), SrgbEncode(lin.g), SrgbEncode(lin.b)};
      }
    }
  }
  p.Colour(backing_colour);
  band(bounds[last], nullptr);

  // Spheres the plane cuts: circles of radius sqrt(r^2 - dy^2).
  std::vector<int> cut_spheres(layers, 0), cut_platelets(layers, 0);
  for (const worker::PlacedSphere& s : g.spheres()) {
    const double dy = s.center.y - y0;
    if (std::abs(dy) >= s.radius) continue;
    const double rc = std::sqrt(s.radius * s.radius - dy * dy);
    if (s.center.x + rc < L.x0_um || s.center.x - rc > x1) continue;
    if (s.center.z + rc < L.z_bottom_um) continue;  // below the frame
    const proto::PigmentSpheres& spec = m.layers(s.layer).spheres();
    p.Colour(Transmitted(spec.absorption(), 2 * s.radius, {0.75, 0.80, 0.88}));
    cairo_new_path(cr);
    cairo_arc(cr, X(s.center.x), Z(s.center.z), rc * L.scale, 0, 2 * M_PI);
    cairo_fill_preserve(cr);
    p.Grey(0.2);
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
    ++cut_spheres[s.layer];
  }
  // Platelets and flakes: the polygon the plane cuts from the box, with a stroke so the
  // thinnest stay visible.
  const worker::PlacedPlatelet* inset = nullptr;  // the longest cut coated platelet
  double inset_len = 0;
  for (const worker::PlacedPlatelet& q : g.platelets()) {
    const std::vector<Point> poly = CutPlatelet(q, y0, q.z[0], q.z[3]);
    if (poly.size() < 3) continue;
    double lo = poly[0].x, hi = poly[0].x;
    for (const Point& pt : poly) lo = std::min(lo, pt.x), hi = std::max(hi, pt.x);
    if (hi < L.x0_um || lo > x1) continue;
    double top_z = poly[0].z;
    for (const Point& pt : poly) top_z = std::max(top_z, pt.z);
    if (top_z < L.z_bottom_um) continue;  // below the frame
    const double visible = std::min(hi, x1) - std::max(lo, L.x0_um);
    if (!q.flake && (!inset || visible > inset_len)) inset = &q, inset_len = visible;
    p.Colour(q.flake ? kFlakeColour : kPlateletColour);
    cairo_new_path(cr);
    for (const Point& pt : poly) cairo_line_to(cr, X(pt.x), Z(pt.z));
    cairo_close_path(cr);
    cairo_fill_preserve(cr);
    cairo_set_line_width(cr, kMinStrokePx);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    cairo_stroke(cr);
    ++cut_platelets[q.layer];
  }
  // Boundary lines.
  p.Grey(0.15);
  cairo_set_line_width(cr, 1.0);
  for (int k = 0; k <= last; ++k) {
    cairo_new_path(cr);
    for (const Point& pt : bounds[k]) cairo_line_to(cr, X(pt.x), Z(pt.z));
    cairo_stroke(cr);
  }
  cairo_restore(cr);
  p.Grey(0.2);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, L.section_x, L.section_y, L.section_w, L.section_h);
  cairo_stroke(cr);

  // Labels to the right, each at its region's middle, pushed down so none overlaps.
  std::vector<LabelBlock> blocks;
  const double top_mean = g.BoundaryMeanZ(0);
  blocks.push_back({Z(0.5 * (L.z_top_um + top_mean)),
                    {absl::StrCat("ambient: ", IndexText(m.ambient_refractive_index(),
                                                         proto::AmbientIndex(m)))}});
  for (int k = 0; k < layers; ++k) {
    const proto::Layer& l = m.layers(k);
    LabelBlock b;
    // The middle of the part of the layer in the frame.
    const double shown_top = std::min(g.BoundaryMeanZ(k), L.z_top_um);
    const double shown_bottom = std::max(g.BoundaryMeanZ(k + 1), L.z_bottom_um);
    b.target_y = Z(0.5 * (shown_top + std::max(shown_bottom, std::min(shown_top, L.z_bottom_um))));
    if (shown_bottom < shown_top) b.target_y = Z(0.5 * (shown_top + shown_bottom));
    b.lines.push_back(absl::StrCat(l.name().empty() ? absl::StrCat("layer ", k) : l.name(), ": ",
                                   IndexText(l.refractive_index(), proto::LayerIndex(l)), ", ",
                                   G(proto::LayerThicknessUm(l)), " \u00b5m thick"));
    if (l.top().has_gaussian() && l.top().gaussian().rms_height_um() > 0) {
      b.lines.push_back(absl::StrCat("  rough top: rms height ",
                                     G(l.top().gaussian().rms_height_um()),
                                     " \u00b5m, correlation length ",
                                     G(l.top().gaussian().correlation_length_um()), " \u00b5m"));
    }
    if (l.has_spheres()) {
      const proto::PigmentSpheres& s = l.spheres();
      b.lines.push_back(absl::StrCat(
          "  spheres \u2300 ", G(s.diameter_um()), " \u00b5m",
          s.diameter_spread() > 0 ? absl::StrCat(" \u00b1", G(100 * s.diameter_spread()), "%") : "",
          ", ", IndexText(s.refractive_index(), proto::SpheresIndex(s)),
          s.absorption().value_size() > 0 ? ", absorbing" : ""));
      b.lines.push_back(
          absl::StrCat("    ", AmountText(s.has_count(), s.count(), s.volume_fraction(), "spheres"),
                       "; ", cut_spheres[k], " cut here"));
    }
    if (l.has_platelets()) {
      const proto::Platelets& s = l.platelets();
      const double ci = proto::CoatingIndex(s);
      b.lines.push_back(absl::StrCat("  platelets ", G(s.width_um()),
                                     " \u00b5m square, tilt \u03c3 ", G(s.tilt_sigma_deg()),
                                     "\u00b0"));
      b.lines.push_back(absl::StrCat("    coating ", IndexText(s.coating_refractive_index(), ci),
                                     ", ", G(s.coating_optical_thickness_nm() / ci),
                                     " nm each face; mica ",
                                     IndexText(s.mica_refractive_index(), proto::MicaIndex(s))));
      b.lines.push_back(absl::StrCat(
          "    mica ", G(s.mica_min_thickness_nm()), "\u2013", G(s.mica_max_thickness_nm()),
          " nm; ", AmountText(s.has_count(), s.count(), s.volume_fraction(), "platelets"), "; ",
          cut_platelets[k], " cut here"));
    }
    if (l.has_flakes()) {
      const proto::Flakes& f = l.flakes();
      std::string metal = f.refractive_index().has_library() ? f.refractive_index().library()
                                                             : std::string("metal");
      if (absl::StatusOr<proto::RefractiveIndex> ri = proto::ResolveLibrary(f.refractive_index());
          ri.ok()) {
        const proto::OpticalConstant c = proto::EvaluateIndex(*ri, proto::kReferenceWavelengthNm);
        metal += absl::StrCat(" (n ", G(c.n), ", k ", G(c.k), " at 550 nm)");
      }
      b.lines.push_back(absl::StrCat("  flakes ", G(f.width_um()), " \u00b5m square, ",
                                     G(f.thickness_um()), " \u00b5m thick, ", metal));
      b.lines.push_back(
          absl::StrCat("    tilt \u03c3 ", G(f.tilt_sigma_deg()), "\u00b0; ",
                       AmountText(f.has_count(), f.count(), f.volume_fraction(), "flakes"), "; ",
                       cut_platelets[k], " cut here"));
    }
    blocks.push_back(std::move(b));
  }
  const char* kinds[] = {"black absorber", "Lambertian reflector", "clear half-space"};
  blocks.push_back({Z(0.5 * (g.BoundaryMeanZ(last) + L.z_bottom_um)),
                    {absl::StrCat(L.cut_below ? "backing (below the frame): " : "backing: ",
                                  kinds[std::clamp(int(back.kind()), 0, 2)],
                                  back.kind() == proto::Backing::LAMBERTIAN
                                      ? ""
                                      : absl::StrCat(", ", IndexText(back.refractive_index(),
                                                                     proto::BackingIndex(m))))}});
  const double lx = L.section_x + L.section_w + 26, line_h = 15;
  double next = L.section_y + 10;
  p.Font(11);
  for (LabelBlock& b : blocks) {
    b.target_y = std::clamp(b.target_y, L.section_y + 4, L.section_y + L.section_h - 4);
    const double h = line_h * b.lines.size();
    const double y = std::max(b.target_y - h / 2 + 10, next);
    next = y + h + 6;
    p.Grey(0.55);
    cairo_set_line_width(cr, 0.8);
    cairo_move_to(cr, L.section_x + L.section_w + 2, b.target_y);
    cairo_line_to(cr, lx - 4, y - 4);
    cairo_stroke(cr);
    p.Grey(0.1);
    for (size_t i = 0; i < b.lines.size(); ++i) p.Text(b.lines[i], lx, y + i * line_h);
  }

  // Scale bar and notes.
  // Scale bar: the largest 1, 2 or 5 times a power of ten up to a fifth of the window.
  double bar = 1;
  {
    const double target = L.span_um / 5;
    const double e = std::pow(10.0, std::floor(std::log10(target)));
    for (double s : {1.0, 2.0, 5.0}) {
      if (s * e <= target) bar = s * e;
    }
  }
  const double by = L.section_y + L.section_h + 22;
  p.Grey(0.1);
  cairo_set_line_width(cr, 3);
  cairo_move_to(cr, L.section_x, by);
  cairo_line_to(cr, L.section_x + bar * L.scale, by);
  cairo_stroke(cr);
  p.Font(11);
  p.Text(absl::StrCat(G(bar), " \u00b5m"), L.section_x + bar * L.scale + 8, by + 4);
  if (inset) {
    // One platelet's three films, magnified so its total thickness is 60 px: the one with the
    // longest cut in the frame (named by where its cut is).
    const double ix = L.section_x, iy = by + 44, iw = kInsetW, ih = kInsetH;
    const double t_um = inset->z[3] - inset->z[0], mag = 60 / t_um;
    const double film_x = ix + 180, film_w = iw - 190, film_y = iy + 30;
    const Colour coating{0.97, 0.80, 0.35}, mica{0.80, 0.50, 0.05};
    const double h0 = (inset->z[1] - inset->z[0]) * mag, h1 = (inset->z[2] - inset->z[1]) * mag,
                 h2 = (inset->z[3] - inset->z[2]) * mag;
    p.Colour(LayerColour(m, inset->layer));
    cairo_rectangle(cr, film_x, iy + 8, film_w, ih - 16);
    cairo_fill(cr);
    p.Colour(coating);
    cairo_rectangle(cr, film_x, film_y, film_w, h2);
    cairo_rectangle(cr, film_x, film_y + h2 + h1, film_w, h0);
    cairo_fill(cr);
    p.Colour(mica);
    cairo_rectangle(cr, film_x, film_y + h2, film_w, h1);
    cairo_fill(cr);
    p.Grey(0.3);
    cairo_set_line_width(cr, 0.8);
    cairo_rectangle(cr, film_x, iy + 8, film_w, ih - 16);
    cairo_stroke(cr);
    p.Font(11, true);
    p.Grey(0.1);
    p.Text("one platelet's films", ix, iy + 20);
    p.Font(10);
    const std::vector<Point> cut = CutPlatelet(*inset, y0, inset->z[0], inset->z[3]);
    double lo = cut[0].x, hi = cut[0].x, zs = 0;
    for (const Point& pt : cut) lo = std::min(lo, pt.x), hi = std::max(hi, pt.x), zs += pt.z;
    p.Text(absl::StrFormat("the one cut at x %.4g\u2013%.4g \u00b5m,", lo, hi), ix, iy + 36);
    p.Text(absl::StrFormat("z %.3g \u00b5m; thickness \u00d7%.0f", zs / cut.size(), mag / L.scale),
           ix, iy + 50);
    const proto::Platelets& spec = m.layers(inset->layer).platelets();
    const double ci = proto::CoatingIndex(spec), mi = proto::MicaIndex(spec);
    p.Text(absl::StrFormat("coating n %.3g, %.0f nm", ci, 1000 * (inset->z[3] - inset->z[2])),
           film_x + 6, film_y + h2 / 2 + 4);
    p.Colour({1, 1, 1});
    p.Text(absl::StrFormat("mica n %.3g, %.0f nm (this platelet's draw)", mi,
                           1000 * (inset->z[2] - inset->z[1])),
           film_x + 6, film_y + h2 + h1 / 2 + 4);
    p.Grey(0.1);
    p.Text(absl::StrFormat("coating n %.3g, %.0f nm", ci, 1000 * (inset->z[1] - inset->z[0])),
           film_x + 6, film_y + h2 + h1 + h0 / 2 + 4);
    p.Text(absl::StrFormat("%.4g \u00b5m wide", 2 * inset->half_width), film_x + film_w - 4,
           iy + ih - 12, 1);
  }
  p.Grey(0.35);
  p.Font(10);
  p.Text(absl::StrFormat("Positions as the worker places them (seeded); platelets and flakes are "
                         "stroked %.1f px wide so the thinnest show.%s",
                         kMinStrokePx,
                         L.cut_below ? absl::StrFormat(" The stack continues below the frame, "
                                                       "to z = %.4g \u00b5m.",
                                                       g.BoundaryMeanZ(last))
                                     : ""),
         L.section_x, by + 24);
}

absl::Status CairoError(cairo_status_t status, const std::string& path) {
  return absl::InternalError(
      absl::StrCat("cannot write ", path, ": ", cairo_status_to_string(status)));
}

}  // namespace

Colour LayerColour(const proto::Material& material, int k) {
  const double n = proto::LayerIndex(material.layers(k));
  const double t = std::clamp((n - 1.0) / 1.5, 0.0, 1.0);  // 1 -> 0, 2.5 -> 1
  Colour clear{0.90 - 0.25 * t, 0.94 - 0.20 * t, 0.98 - 0.12 * t};
  const proto::Layer& l = material.layers(k);
  if (l.absorption().value_size() > 0) {
    return Transmitted(l.absorption(), std::min(10.0, proto::LayerThicknessUm(l)), clear);
  }
  return clear;
}

absl::StatusOr<Layout> ComputeLayout(const proto::Material& material, const Options& options) {
  absl::StatusOr<worker::Microstructure> g = worker::Microstructure::Build(material);
  if (!g.ok()) return g.status();
  return LayoutFor(material, *g, options);
}

absl::Status Draw(const proto::Material& material, const Options& options,
                  const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : absl::AsciiStrToLower(path.substr(dot));
  if (ext != ".png" && ext != ".svg") {
    return absl::InvalidArgumentError(absl::StrCat(
        "-o ", path, ": unknown image format; the file name must end in .png or .svg"));
  }
  absl::StatusOr<worker::Microstructure> g = worker::Microstructure::Build(material);
  if (!g.ok()) return g.status();
  absl::StatusOr<Layout> L = LayoutFor(material, *g, options);
  if (!L.ok()) return L.status();
  const bool png = ext == ".png";
  cairo_surface_t* surface =
      png ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, L->width, L->height)
          : cairo_svg_surface_create(path.c_str(), L->width, L->height);
  std::unique_ptr<cairo_surface_t, void (*)(cairo_surface_t*)> guard(surface,
                                                                     cairo_surface_destroy);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    return CairoError(cairo_surface_status(surface), path);
  }
  cairo_t* cr = cairo_create(surface);
  DrawSection(cr, material, *g, *L);
  const cairo_status_t drawn = cairo_status(cr);
  cairo_destroy(cr);
  if (drawn != CAIRO_STATUS_SUCCESS) return CairoError(drawn, path);
  if (png) {
    const cairo_status_t w = cairo_surface_write_to_png(surface, path.c_str());
    if (w != CAIRO_STATUS_SUCCESS) return CairoError(w, path);
  } else {
    cairo_surface_finish(surface);
    if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
      return CairoError(cairo_surface_status(surface), path);
    }
  }
  return absl::OkStatus();
}

}  // namespace gonio::client::section
