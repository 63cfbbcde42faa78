// Drawing a PlotData with cairo: one drawing function on a cairo_t, given an image surface (then
// written as PNG) or an SVG surface, so the two formats cannot drift apart.
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "plot.h"

namespace gonio::client::plot {
namespace {

constexpr const char* kFont = "DejaVu Sans";  // fonts-dejavu-core: Greek letters and degree sign
constexpr double kOrange[3] = {0.90, 0.45, 0.05};

// Nice axis steps (1, 2, 5 times a power of ten) giving about `ticks` intervals up to `max`.
double NiceStep(double max, int ticks) {
  if (!(max > 0)) return 1;
  const double raw = max / ticks;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10 * p;
}

// Axis numbers: plain for 0.001 .. 9999, else m x 10^e with a superscript exponent.
std::string Tick(double v) {
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e3 && a < 1e4) return absl::StrFormat("%.0f", v);
  if (a >= 1e-3 && a < 1e4) return absl::StrFormat("%.3g", v);
  const int e = int(std::floor(std::log10(a) + 1e-9));
  const double m = v / std::pow(10.0, e);
  static const char* kSup[] = {"\u2070", "\u00b9", "\u00b2", "\u00b3", "\u2074",
                               "\u2075", "\u2076", "\u2077", "\u2078", "\u2079"};
  std::string exp = e < 0 ? "\u207b" : "";
  for (char c : std::to_string(std::abs(e))) exp += kSup[c - '0'];
  const std::string mant = std::abs(m - 1) < 1e-6 ? "" : absl::StrFormat("%.3g\u00d7", m);
  return absl::StrCat(mant, "10", exp);
}

double SliceMax(const PlotData& d) {
  double m = 0;
  for (const SlicePoint& p : d.slice) {
    if (p.spike) continue;  // drawn as a marker at the rim
    for (int b : d.curve_bins) m = std::max(m, p.value[b]);
    m = std::max(m, p.luminance);
  }
  return m;
}

class Painter {
 public:
  Painter(cairo_t* cr, double s) : cr_(cr), s_(s) {}

  void Font(double size, bool bold = false) {
    cairo_select_font_face(cr_, kFont, CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_, size * s_);
  }
  double Width(const std::string& t) {
    cairo_text_extents_t e;
    cairo_text_extents(cr_, t.c_str(), &e);
    return e.x_advance;
  }
  // Text with its anchor at (x, y): halign 0 left, 0.5 centre, 1 right; vcentre puts the
  // middle of the capitals at y, else y is the baseline.
  void Text(const std::string& t, double x, double y, double halign = 0, bool vcentre = false) {
    cairo_font_extents_t fe;
    cairo_font_extents(cr_, &fe);
    const double w = Width(t);
    const double dy = vcentre ? 0.36 * cairo_get_font_matrix_size() : 0;
    cairo_move_to(cr_, x - halign * w, y + dy);
    cairo_show_text(cr_, t.c_str());
  }
  // The text cut with an ellipsis to fit `width`.
  std::string Fit(std::string t, double width) {
    if (Width(t) <= width) return t;
    while (!t.empty() && Width(t + "\u2026") > width) {
      t.pop_back();
      while (!t.empty() && (static_cast<unsigned char>(t.back()) & 0xC0) == 0x80) t.pop_back();
      if (!t.empty() && (static_cast<unsigned char>(t.back()) & 0x80)) t.pop_back();
    }
    return t + "\u2026";
  }
  void Colour(double r, double g, double b, double a = 1) {
    cairo_set_source_rgba(cr_, r, g, b, a);
  }
  void Colour(const Rgb& c) { cairo_set_source_rgb(cr_, c.r, c.g, c.b); }
  void Line(double w) { cairo_set_line_width(cr_, w * s_); }
  void Dash(double on) {
    if (on > 0) {
      const double d[2] = {on * s_, on * s_};
      cairo_set_dash(cr_, d, 2, 0);
    } else {
      cairo_set_dash(cr_, nullptr, 0, 0);
    }
  }
  void Segment(double x0, double y0, double x1, double y1) {
    cairo_move_to(cr_, x0, y0);
    cairo_line_to(cr_, x1, y1);
    cairo_stroke(cr_);
  }
  cairo_t* cr() { return cr_; }
  double s() const { return s_; }

 private:
  double cairo_get_font_matrix_size() {
    cairo_matrix_t m;
    cairo_get_font_matrix(cr_, &m);
    return m.yy;
  }
  cairo_t* cr_;
  double s_;
};

Rgb CurveColour(double nm) {
  const Rgb c = WavelengthDisplayColour(nm);
  // Encoded for display, and a little darker: yellow at full brightness vanishes on white.
  return {0.85 * SrgbEncode(c.r), 0.85 * SrgbEncode(c.g), 0.85 * SrgbEncode(c.b)};
}

// ---------------------------------------------------------------------------------------------
// (a) The polar slice.

void DrawSlice(Painter& p, const PlotData& d, const PlotLayout& L) {
  cairo_t* cr = p.cr();
  const double s = p.s();
  const PolarAxes& A = L.polar;
  const Rect& R = L.slice_panel;
  p.Colour(0.1, 0.1, 0.1);
  p.Font(14, true);
  p.Text(absl::StrCat("(a) ", d.has_transmission ? "BRDF / BTDF" : "BRDF",
                      " in the plane of incidence", d.log_scale ? " (log scale)" : ""),
         R.x, R.y + 14 * s);
  p.Font(11);
  p.Colour(0.35, 0.35, 0.35);
  p.Text(absl::StrCat("\u2190 towards the light (\u03c6 = ", absl::StrFormat("%g", d.phi_deg),
                      "\u00b0)"),
         R.x, R.y + 32 * s);
  p.Text(absl::StrCat("mirror side (\u03c6 = ",
                      absl::StrFormat("%g", std::fmod(d.phi_deg + 180, 360)), "\u00b0) \u2192"),
         R.x + R.w, R.y + 32 * s, 1);

  // Rings and their value labels.
  std::vector<double> rings;
  if (A.log_scale) {
    for (double v = A.r_max; v > A.r_min * 1.0001; v /= 10) rings.push_back(v);
  } else {
    const double step = NiceStep(A.r_max, 4);
    for (double v = step; v <= A.r_max * 1.0001; v += step) rings.push_back(v);
  }
  const double a0 = A.full_circle ? 0 : kPi, a1 = A.full_circle ? 2 * kPi : 2 * kPi;
  p.Line(0.8);
  for (double v : rings) {
    const double r = PolarRadius(A, v);
    p.Colour(0.82, 0.82, 0.82);
    cairo_new_sub_path(cr);
    cairo_arc(cr, A.cx, A.cy, r, a0, a1);
    cairo_stroke(cr);
  }
  // Spokes every 30 degrees of theta_o, labelled at the outer ring.
  p.Font(11);
  const int lo = A.full_circle ? -150 : -90, hi = A.full_circle ? 180 : 90;
  for (int a = lo; a <= hi; a += 30) {
    double x, y;
    PolarPoint(A, a, A.r_max, &x, &y);
    p.Colour(0.82, 0.82, 0.82);
    p.Line(a % 90 == 0 ? 1.0 : 0.6);
    p.Segment(A.cx, A.cy, x, y);
    if (std::abs(a + d.theta_deg) < 8) continue;  // the incident arrow is there
    const double t = Radians(a);
    const double lx = A.cx + (A.radius + 13 * s) * std::sin(t);
    const double ly = A.cy - (A.radius + 13 * s) * std::cos(t);
    p.Colour(0.3, 0.3, 0.3);
    const double ha = std::abs(std::sin(t)) < 0.2 ? 0.5 : (std::sin(t) > 0 ? 0 : 1);
    p.Text(absl::StrCat(std::abs(a), "\u00b0"), lx, ly, ha, true);
  }
  // The surface.
  p.Colour(0.2, 0.2, 0.2);
  p.Line(1.6);
  p.Segment(A.cx - A.radius - 6 * s, A.cy, A.cx + A.radius + 6 * s, A.cy);
  // Ring values along the surface line (below it; above it for a full circle).
  p.Font(10);
  p.Colour(0.3, 0.3, 0.3);
  const double ty = A.full_circle ? A.cy - 4 * s : A.cy + 14 * s;
  const size_t every = rings.size() > 5 ? 2 : 1;  // log scales of many decades: every other
  for (size_t k = 0; k < rings.size(); k += every) {
    p.Text(Tick(rings[k]), A.cx + PolarRadius(A, rings[k]), ty, 0.5);
  }
  if (!A.log_scale) p.Text("0", A.cx, ty, 0.5);
  p.Font(11);
  p.Text(absl::StrCat("radius: f (1/sr)", A.log_scale ? ", logarithmic" : "",
                      "; angle: \u03b8o (degrees)"),
         A.cx, A.full_circle ? A.cy + A.radius + 44 * s : A.cy + 32 * s, 0.5);

  // Mirror direction (dashed) and the incident light (an arrow pointing at the surface).
  {
    double x, y;
    PolarPoint(A, d.theta_deg, A.r_max, &x, &y);
    p.Colour(0.55, 0.55, 0.55);
    p.Line(1);
    p.Dash(4);
    p.Segment(A.cx, A.cy, x, y);
    p.Dash(0);
    const double t = Radians(-d.theta_deg);
    const double r0 = A.radius + 34 * s, r1 = A.radius + 4 * s;
    const double x0 = A.cx + r0 * std::sin(t), y0 = A.cy - r0 * std::cos(t);
    const double x1 = A.cx + r1 * std::sin(t), y1 = A.cy - r1 * std::cos(t);
    p.Colour(kOrange[0], kOrange[1], kOrange[2]);
    p.Line(2.5);
    p.Segment(x0, y0, x1, y1);
    const double ux = (x1 - x0) / (r0 - r1), uy = (y1 - y0) / (r0 - r1);
    cairo_move_to(cr, x1, y1);
    cairo_line_to(cr, x1 - 9 * s * ux - 5 * s * uy, y1 - 9 * s * uy + 5 * s * ux);
    cairo_line_to(cr, x1 - 9 * s * ux + 5 * s * uy, y1 - 9 * s * uy - 5 * s * ux);
    cairo_close_path(cr);
    cairo_fill(cr);
    p.Font(11, true);
    const double lx = A.cx + (r0 + 4 * s) * std::sin(t), ly = A.cy - (r0 + 4 * s) * std::cos(t);
    p.Text(absl::StrFormat("light %g\u00b0", d.theta_deg), lx, ly - 4 * s,
           d.theta_deg > 20 ? 1 : 0.5);
  }

  // The curves, clipped to the axes.
  cairo_save(cr);
  cairo_new_path(cr);
  cairo_arc(cr, A.cx, A.cy, A.radius + 1.5 * s, 0, 2 * kPi);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  // Separate polylines for reflection and transmission: they do not join at the horizon.
  auto polyline = [&](auto value_of) {
    bool open = false, last_t = false;
    for (const SlicePoint& pt : d.slice) {
      if (pt.spike) {  // a break: the spike is a marker
        open = false;
        continue;
      }
      const bool t = std::abs(pt.angle_deg) > 90;
      double x, y;
      PolarPoint(A, pt.angle_deg, value_of(pt), &x, &y);
      if (!open || t != last_t) {
        cairo_move_to(cr, x, y);
      } else {
        cairo_line_to(cr, x, y);
      }
      open = true, last_t = t;
    }
  };
  // Wavelengths whose display colours look alike (the red end saturates to one red) are told
  // apart by dashes.
  std::vector<double> dashes;
  for (size_t k = 0; k < d.curve_bins.size(); ++k) {
    const Rgb c = CurveColour(d.wavelength_nm[d.curve_bins[k]]);
    int alike = 0;
    for (size_t q = 0; q < k; ++q) {
      const Rgb o = CurveColour(d.wavelength_nm[d.curve_bins[q]]);
      if (std::abs(c.r - o.r) + std::abs(c.g - o.g) + std::abs(c.b - o.b) < 0.25) ++alike;
    }
    dashes.push_back(alike == 0 ? 0 : 2 + 2 * alike);
  }
  for (size_t k = 0; k < d.curve_bins.size(); ++k) {
    const int b = d.curve_bins[k];
    p.Colour(CurveColour(d.wavelength_nm[b]));
    p.Line(1.8);
    p.Dash(dashes[k]);
    polyline([b](const SlicePoint& pt) { return pt.value[b]; });
    cairo_stroke(cr);
  }
  p.Dash(0);
  // Luminance: a dark casing, then each segment in the spectrum's own colour.
  p.Colour(0.15, 0.15, 0.15);
  p.Line(5);
  polyline([](const SlicePoint& pt) { return pt.luminance; });
  cairo_stroke(cr);
  p.Line(2.6);
  for (size_t k = 0; k + 1 < d.slice.size(); ++k) {
    const SlicePoint &a = d.slice[k], &b = d.slice[k + 1];
    if ((std::abs(a.angle_deg) > 90) != (std::abs(b.angle_deg) > 90)) continue;
    if (a.spike || b.spike) continue;
    double x0, y0, x1, y1;
    PolarPoint(A, a.angle_deg, a.luminance, &x0, &y0);
    PolarPoint(A, b.angle_deg, b.luminance, &x1, &y1);
    p.Colour(a.colour);
    p.Segment(x0, y0, x1, y1);
  }
  cairo_restore(cr);

  // The spike: a triangle at the rim pointing outwards along its angle, with its value, so the
  // lobe keeps the radius's scale.
  if (d.spike) {
    const double t = Radians(d.spike_angle_deg);
    const double ux = std::sin(t), uy = -std::cos(t);  // outwards
    const double r0 = A.radius - 16 * s, r1 = A.radius;
    const double x0 = A.cx + r0 * ux, y0 = A.cy + r0 * uy, x1 = A.cx + r1 * ux, y1 = A.cy + r1 * uy;
    p.Colour(0.1, 0.1, 0.1);
    p.Line(1.2);
    p.Dash(3);
    p.Segment(A.cx + 0.5 * A.radius * ux, A.cy + 0.5 * A.radius * uy, x0, y0);
    p.Dash(0);
    cairo_move_to(cr, x1, y1);
    cairo_line_to(cr, x0 - 6 * s * uy, y0 + 6 * s * ux);
    cairo_line_to(cr, x0 + 6 * s * uy, y0 - 6 * s * ux);
    cairo_close_path(cr);
    cairo_fill(cr);
    // Its value outside the rim, beyond the spoke labels.
    p.Font(11, true);
    const std::string label = absl::StrCat("spike Y ", Tick(d.spike_luminance), " /sr");
    const std::string label2 = absl::StrCat("off scale; bins up to ", Tick(d.spike_max_value));
    const double ha = std::abs(ux) < 0.3 ? 0.5 : (ux > 0 ? 0 : 1);
    const double lx = A.cx + (A.radius + 24 * s) * ux, ly = A.cy + (A.radius + 24 * s) * uy;
    p.Text(label, lx, ly - 6 * s, ha);
    p.Font(10);
    p.Text(label2, lx, ly + 7 * s, ha);
  }

  // Legend below the axes, flowing over lines.
  p.Font(11);
  double x = R.x, y = 0;
  struct Entry {
    std::string label;
    Rgb colour;
    bool luminance;
    double dash = 0;
  };
  std::vector<Entry> entries;
  for (size_t k = 0; k < d.curve_bins.size(); ++k) {
    const int b = d.curve_bins[k];
    entries.push_back({absl::StrFormat("%g nm", d.wavelength_nm[b]),
                       CurveColour(d.wavelength_nm[b]), false, dashes[k]});
  }
  entries.push_back({"luminance Y, in the spectrum's sRGB colour", {1, 1, 1}, true});
  // Measure the lines first, to place the block at the bottom of the panel.
  std::vector<std::vector<int>> lines(1);
  double w = 0;
  for (size_t k = 0; k < entries.size(); ++k) {
    const double ew = 30 * s + p.Width(entries[k].label) + 16 * s;
    if (w + ew > R.w && !lines.back().empty()) lines.emplace_back(), w = 0;
    lines.back().push_back(int(k));
    w += ew;
  }
  y = L.legend_y;
  for (const std::vector<int>& line : lines) {
    x = R.x;
    for (int k : line) {
      const Entry& e = entries[k];
      if (e.luminance) {
        p.Colour(0.15, 0.15, 0.15);
        p.Line(5);
        p.Segment(x + 2 * s, y - 4 * s, x + 24 * s, y - 4 * s);
        p.Line(2.6);
        // A few hues of the colour curve, so the legend says "coloured".
        const Rgb hues[3] = {{1, 0.55, 0.35}, {1, 1, 1}, {0.45, 0.6, 1}};
        for (int h = 0; h < 3; ++h) {
          p.Colour(hues[h]);
          p.Segment(x + (2 + 7.3 * h) * s, y - 4 * s, x + (2 + 7.3 * (h + 1)) * s, y - 4 * s);
        }
      } else {
        p.Colour(e.colour);
        p.Line(2.2);
        p.Dash(e.dash);
        p.Segment(x + 2 * s, y - 4 * s, x + 24 * s, y - 4 * s);
        p.Dash(0);
      }
      p.Colour(0.1, 0.1, 0.1);
      p.Text(e.label, x + 30 * s, y);
      x += 30 * s + p.Width(e.label) + 16 * s;
    }
    y += 18 * s;
  }
}

// ---------------------------------------------------------------------------------------------
// (b) The albedo spectrum.

void DrawAlbedo(Painter& p, const PlotData& d, const Rect& R) {
  cairo_t* cr = p.cr();
  const double s = p.s();
  p.Colour(0.1, 0.1, 0.1);
  p.Font(14, true);
  p.Text(absl::StrCat("(b) albedo", d.interpolated ? " (interpolated)" : "",
                      d.has_variance ? ", error bars \u00b11\u03c3" : ", no variance stored"),
         R.x, R.y + 14 * s);
  const Rect a{R.x + 56 * s, R.y + 44 * s, R.w - 56 * s - 10 * s, R.h - 44 * s - 44 * s};
  double top = 0;
  for (size_t b = 0; b < d.reflectance.size(); ++b) {
    top = std::max(top, d.reflectance[b] + d.reflectance_sigma[b]);
    if (d.has_transmission) top = std::max(top, d.transmittance[b] + d.transmittance_sigma[b]);
  }
  top = std::max(top * 1.12, 1e-3);
  const double ystep = NiceStep(top, 5);
  top = std::ceil(top / ystep - 1e-9) * ystep;
  const double span = d.max_nm - d.min_nm;
  const double xstep = span > 250 ? 50 : NiceStep(span, 6);
  auto X = [&](double nm) { return a.x + (nm - d.min_nm) / span * a.w; };
  auto Y = [&](double v) { return a.y + a.h - v / top * a.h; };

  p.Font(10);
  p.Line(0.7);
  for (double v = 0; v <= top * 1.0001; v += ystep) {
    p.Colour(0.88, 0.88, 0.88);
    p.Segment(a.x, Y(v), a.x + a.w, Y(v));
    p.Colour(0.3, 0.3, 0.3);
    p.Text(Tick(v), a.x - 5 * s, Y(v), 1, true);
  }
  for (double nm = std::ceil(d.min_nm / xstep) * xstep; nm <= d.max_nm + 1e-9; nm += xstep) {
    p.Colour(0.88, 0.88, 0.88);
    p.Segment(X(nm), a.y, X(nm), a.y + a.h);
    p.Colour(0.3, 0.3, 0.3);
    p.Text(absl::StrFormat("%g", nm), X(nm), a.y + a.h + 14 * s, 0.5);
  }
  // A strip of the wavelengths' colours under the axis.
  for (size_t b = 0; b < d.wavelength_nm.size(); ++b) {
    const double w = span / d.wavelength_nm.size();
    p.Colour(CurveColour(d.wavelength_nm[b]));
    cairo_rectangle(cr, X(d.min_nm + b * w), a.y + a.h,
                    X(d.min_nm + (b + 1) * w) - X(d.min_nm + b * w), 3 * s);
    cairo_fill(cr);
  }
  p.Colour(0.2, 0.2, 0.2);
  p.Line(1);
  cairo_rectangle(cr, a.x, a.y, a.w, a.h);
  cairo_stroke(cr);
  p.Font(11);
  p.Text("wavelength \u03bb (nm)", a.x + a.w / 2, a.y + a.h + 32 * s, 0.5);
  cairo_save(cr);
  cairo_translate(cr, R.x + 12 * s, a.y + a.h / 2);
  cairo_rotate(cr, -kPi / 2);
  p.Text(p.Width("albedo (fraction of incident power)") < a.h
             ? "albedo (fraction of incident power)"
             : "albedo",
         0, 0, 0.5);
  cairo_restore(cr);

  auto series = [&](const std::vector<double>& v, const std::vector<double>& e, bool square,
                    double dash) {
    p.Colour(0.15, 0.15, 0.15);
    p.Line(1.4);
    p.Dash(dash);
    for (size_t b = 0; b < v.size(); ++b) {
      if (b == 0)
        cairo_move_to(cr, X(d.wavelength_nm[b]), Y(v[b]));
      else
        cairo_line_to(cr, X(d.wavelength_nm[b]), Y(v[b]));
    }
    cairo_stroke(cr);
    p.Dash(0);
    p.Line(1.1);
    for (size_t b = 0; b < v.size(); ++b) {
      const double x = X(d.wavelength_nm[b]);
      if (e[b] > 0) {
        p.Colour(0.15, 0.15, 0.15);
        p.Segment(x, Y(v[b] - e[b]), x, Y(v[b] + e[b]));
        p.Segment(x - 3 * s, Y(v[b] - e[b]), x + 3 * s, Y(v[b] - e[b]));
        p.Segment(x - 3 * s, Y(v[b] + e[b]), x + 3 * s, Y(v[b] + e[b]));
      }
      p.Colour(CurveColour(d.wavelength_nm[b]));
      if (square)
        cairo_rectangle(cr, x - 3.5 * s, Y(v[b]) - 3.5 * s, 7 * s, 7 * s);
      else
        cairo_arc(cr, x, Y(v[b]), 3.8 * s, 0, 2 * kPi);
      cairo_fill_preserve(cr);
      p.Colour(0.1, 0.1, 0.1);
      p.Line(0.8);
      cairo_stroke(cr);
    }
  };
  series(d.reflectance, d.reflectance_sigma, false, 0);
  if (d.has_transmission) series(d.transmittance, d.transmittance_sigma, true, 5);

  // Legend: one row between the panel title and the axes, so it never covers the data.
  p.Font(11);
  double lx = a.x;
  const double ly = R.y + 34 * s;
  auto entry = [&](const std::string& label, bool square, double dash) {
    p.Colour(0.15, 0.15, 0.15);
    p.Line(1.4);
    p.Dash(dash);
    p.Segment(lx, ly - 4 * s, lx + 22 * s, ly - 4 * s);
    p.Dash(0);
    p.Colour(0.5, 0.5, 0.5);
    if (square)
      cairo_rectangle(cr, lx + 7.5 * s, ly - 7.5 * s, 7 * s, 7 * s);
    else
      cairo_arc(cr, lx + 11 * s, ly - 4 * s, 3.8 * s, 0, 2 * kPi);
    cairo_fill(cr);
    p.Colour(0.1, 0.1, 0.1);
    p.Text(label, lx + 28 * s, ly);
    lx += 28 * s + p.Width(label) + 18 * s;
  };
  entry("reflectance R", false, 0);
  if (d.has_transmission) entry("transmittance T", true, 5);
  p.Colour(d.albedo_colour);
  cairo_rectangle(cr, lx + 4 * s, ly - 11 * s, 14 * s, 12 * s);
  cairo_fill_preserve(cr);
  p.Colour(0.2, 0.2, 0.2);
  p.Line(0.8);
  cairo_stroke(cr);
  p.Text("colour of R (sRGB, D65)", lx + 24 * s, ly);
}

// ---------------------------------------------------------------------------------------------
// (c) The hemisphere map.

// The map's cells in a disc of radius r at (cx, cy), each in colour_of(cell), black between.
template <typename F>
void DrawDisc(Painter& p, const PlotData& d, double cx, double cy, double r, const F& colour_of) {
  cairo_t* cr = p.cr();
  const int n = d.map_grid;
  if (n <= 0) return;
  cairo_surface_t* img = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, n, n);
  cairo_surface_flush(img);
  unsigned char* data = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  for (int j = 0; j < n; ++j) std::fill(data + j * stride, data + j * stride + 4 * n, 0);
  auto byte = [](double v) { return uint32_t(std::lround(std::clamp(v, 0.0, 1.0) * 255)); };
  for (const MapCell& c : d.map) {
    const Rgb col = colour_of(c);
    auto* px = reinterpret_cast<uint32_t*>(data + c.j * stride) + c.i;
    *px = 0xFF000000u | byte(col.r) << 16 | byte(col.g) << 8 | byte(col.b);
  }
  cairo_surface_mark_dirty(img);
  cairo_save(cr);
  cairo_new_path(cr);
  cairo_arc(cr, cx, cy, r, 0, 2 * kPi);
  cairo_clip(cr);
  p.Colour(0, 0, 0);
  cairo_paint(cr);
  cairo_translate(cr, cx - r, cy - r);
  cairo_scale(cr, 2 * r / n, 2 * r / n);
  cairo_set_source_surface(cr, img, 0, 0);
  cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
  cairo_paint(cr);
  cairo_restore(cr);
  cairo_surface_destroy(img);
}

// Rings at 30 and 60 degrees, spokes every 90 degrees of phi, labelled with phi_o; the rim.
void DrawDiscGrid(Painter& p, const PlotData& d, double cx, double cy, double r) {
  cairo_t* cr = p.cr();
  const double s = p.s();
  p.Colour(0.6, 0.6, 0.6, 0.55);
  p.Line(0.7);
  for (double t : {30.0, 60.0}) {
    cairo_new_sub_path(cr);
    cairo_arc(cr, cx, cy, r * t / 90, 0, 2 * kPi);
    cairo_stroke(cr);
  }
  p.Font(10);
  for (int k = 0; k < 4; ++k) {
    const double psi = Radians(90.0 * k);
    p.Colour(0.6, 0.6, 0.6, 0.55);
    p.Segment(cx, cy, cx + r * std::cos(psi), cy - r * std::sin(psi));
    const double phi = std::fmod(std::fmod(90.0 * k + d.phi_deg - 180, 360) + 360, 360);
    p.Colour(0.3, 0.3, 0.3);
    const double lx = cx + (r + 6 * s) * std::cos(psi), ly = cy - (r + 8 * s) * std::sin(psi);
    const double ha = k == 0 ? 0 : k == 2 ? 1 : 0.5;
    p.Text(absl::StrFormat("\u03c6o %g\u00b0", phi), lx, ly + (k == 3 ? 8 * s : 0), ha, k % 2 == 0);
  }
  p.Colour(0.2, 0.2, 0.2);
  p.Line(1.2);
  cairo_new_sub_path(cr);
  cairo_arc(cr, cx, cy, r, 0, 2 * kPi);
  cairo_stroke(cr);
  p.Font(9);
  p.Colour(0.85, 0.85, 0.85);
  p.Text("30\u00b0", cx + 2 * s, cy - r * 30 / 90 - 2 * s);
  p.Text("60\u00b0", cx + 2 * s, cy - r * 60 / 90 - 2 * s);
}

// A specular peak narrower than a cell: a dot in colour c with a grey outline.
void MirrorDot(Painter& p, double x, double y, const Rgb& c) {
  cairo_t* cr = p.cr();
  p.Colour(c);
  cairo_new_sub_path(cr);
  cairo_arc(cr, x, y, 5 * p.s(), 0, 2 * kPi);
  cairo_fill_preserve(cr);
  p.Colour(0.6, 0.6, 0.6);
  p.Line(1);
  cairo_stroke(cr);
}

void DrawMap(Painter& p, const PlotData& d, const PlotLayout& L) {
  cairo_t* cr = p.cr();
  const double s = p.s();
  const Rect& R = L.map_panel;
  const double cx = L.map_cx, cy = L.map_cy, r = L.map_radius;
  p.Colour(0.1, 0.1, 0.1);
  p.Font(14, true);
  p.Text("(c) BRDF over the hemisphere, true colour", R.x, R.y + 14 * s);

  DrawDisc(p, d, cx, cy, r, [](const MapCell& c) { return c.colour; });
  DrawDiscGrid(p, d, cx, cy, r);
  // The light's direction (left) and the mirror direction (right).
  const double ri = r * d.theta_deg / 90;
  p.Colour(kOrange[0], kOrange[1], kOrange[2]);
  p.Line(2);
  cairo_new_sub_path(cr);
  cairo_arc(cr, cx - ri, cy, 5 * s, 0, 2 * kPi);
  cairo_stroke(cr);
  if (d.mirror_peak) {
    // A peak narrower than a cell: a dot in its colour, with its value.
    MirrorDot(p, cx + ri, cy, d.mirror.colour);
  } else {
    // Dark under light, dashed: visible on a black map and on a saturated one.
    p.Line(2.4);
    p.Colour(0.1, 0.1, 0.1);
    cairo_new_sub_path(cr);
    cairo_arc(cr, cx + ri, cy, 5 * s, 0, 2 * kPi);
    cairo_stroke(cr);
    p.Colour(0.85, 0.85, 0.85);
    p.Line(1.2);
    p.Dash(2);
    cairo_new_sub_path(cr);
    cairo_arc(cr, cx + ri, cy, 5 * s, 0, 2 * kPi);
    cairo_stroke(cr);
    p.Dash(0);
  }
  // Colour bar in the map's mean chromaticity (PlotData::bar_colour): a cell of that colour and
  // luminance Y is drawn as the bar at Y.
  const double fmax = d.bar_max_luminance > 0 ? d.bar_max_luminance : 1.0 / d.map_scale;
  const int steps = 64;
  const Rect& B = L.map_bar;
  auto bar_colour = [&](double t) {
    p.Colour(SrgbEncode(t * d.bar_colour.r), SrgbEncode(t * d.bar_colour.g),
             SrgbEncode(t * d.bar_colour.b));
  };
  p.Font(10);
  double notes_y = R.y + R.h - 18 * s;
  if (L.map_bar_below) {
    for (int k = 0; k < steps; ++k) {
      bar_colour((k + 0.5) / steps);
      cairo_rectangle(cr, B.x + k * B.w / steps, B.y, B.w / steps + 0.5, B.h);
      cairo_fill(cr);
    }
    p.Colour(0.2, 0.2, 0.2);
    p.Line(0.8);
    cairo_rectangle(cr, B.x, B.y, B.w, B.h);
    cairo_stroke(cr);
    for (double frac : {0.0, 0.5, 1.0}) {
      const double x = B.x + frac * B.w;
      p.Segment(x, B.y + B.h, x, B.y + B.h + 4 * s);
      p.Text(Tick(frac * fmax), x, B.y + B.h + 16 * s, 0.5);
    }
    p.Text("luminance Y (1/sr) in the map's mean colour; brighter saturates", cx,
           B.y + B.h + 32 * s, 0.5);
    notes_y = B.y + B.h + 56 * s;
  } else {
    for (int k = 0; k < steps; ++k) {
      bar_colour((k + 0.5) / steps);
      cairo_rectangle(cr, B.x, B.y + B.h - (k + 1) * B.h / steps, B.w, B.h / steps + 0.5);
      cairo_fill(cr);
    }
    p.Colour(0.2, 0.2, 0.2);
    p.Line(0.8);
    cairo_rectangle(cr, B.x, B.y, B.w, B.h);
    cairo_stroke(cr);
    for (double frac : {0.0, 0.5, 1.0}) {
      const double y = B.y + B.h - frac * B.h;
      p.Segment(B.x + B.w, y, B.x + B.w + 4 * s, y);
      p.Text(Tick(frac * fmax), B.x + B.w + 6 * s, y, 0, true);
    }
    p.Text("Y (1/sr)", B.x + B.w / 2, B.y - 16 * s, 0.5);
    p.Text("brighter: saturates", B.x + B.w / 2, B.y + B.h + 16 * s, 0.5);
  }
  p.Colour(kOrange[0], kOrange[1], kOrange[2]);
  p.Text("\u25cb light", R.x, notes_y);
  p.Colour(0.45, 0.45, 0.45);
  p.Text(p.Fit(d.mirror_peak ? absl::StrCat("\u25cf mirror: a specular peak narrower than a "
                                            "cell, Y = ",
                                            Tick(d.mirror.luminance), " /sr")
                             : "\u25cc mirror",
               R.w - 52 * s),
         R.x + 52 * s, notes_y);
  p.Colour(0.3, 0.3, 0.3);
  p.Text("seen from above; radius \u221d \u03b8o, 90\u00b0 at the rim", R.x, notes_y + 15 * s);
}

// (d), (e) --polarization: DoLP and AoP of what leaves for unpolarized light, over the same
// hemisphere as (c), each with its scale.
void DrawPolarization(Painter& p, const PlotData& d, const PlotLayout& L) {
  cairo_t* cr = p.cr();
  const double s = p.s();
  const Rect& R = L.polar_panel;
  const double r = L.polar_radius, cy = L.polar_cy;
  const double ri = r * d.theta_deg / 90;
  struct Disc {
    double cx;
    const char* title;
    Rgb (*colour)(const Polarization&);
    const Rect* bar;
  };
  const Disc discs[2] = {
      {L.dolp_cx, "(d) degree of linear polarization, unpolarized light", &DolpColour, &L.dolp_bar},
      {L.aop_cx, "(e) angle of polarization (0\u00b0: s, \u00b190\u00b0: p)", &AopColour,
       &L.aop_bar}};
  for (int k = 0; k < 2; ++k) {
    const Disc& disc = discs[k];
    p.Colour(0.1, 0.1, 0.1);
    p.Font(14, true);
    p.Text(p.Fit(disc.title, R.w / 2 - 8 * s), disc.cx - r - 40 * s, R.y + 14 * s);
    DrawDisc(p, d, disc.cx, cy, r, [&](const MapCell& c) { return disc.colour(c.polar); });
    DrawDiscGrid(p, d, disc.cx, cy, r);
    p.Colour(kOrange[0], kOrange[1], kOrange[2]);
    p.Line(2);
    cairo_new_sub_path(cr);
    cairo_arc(cr, disc.cx - ri, cy, 5 * s, 0, 2 * kPi);
    cairo_stroke(cr);
    if (d.mirror_peak && d.mirror.polar.lit) {
      MirrorDot(p, disc.cx + ri, cy, disc.colour(d.mirror.polar));
    }
    // The scale: vertical, 0 at the bottom.
    const Rect& B = *disc.bar;
    const int steps = 90;
    for (int q = 0; q < steps; ++q) {
      const double t = (q + 0.5) / steps;
      Polarization pol;
      pol.lit = true;
      pol.dolp = k == 0 ? t : 1.0;
      pol.aop_deg = -90 + 180 * t;
      p.Colour(disc.colour(pol));
      cairo_rectangle(cr, B.x, B.y + B.h - (q + 1) * B.h / steps, B.w, B.h / steps + 0.5);
      cairo_fill(cr);
    }
    p.Colour(0.2, 0.2, 0.2);
    p.Line(0.8);
    cairo_rectangle(cr, B.x, B.y, B.w, B.h);
    cairo_stroke(cr);
    p.Font(10);
    for (double frac : {0.0, 0.5, 1.0}) {
      const double y = B.y + B.h - frac * B.h;
      p.Segment(B.x + B.w, y, B.x + B.w + 4 * s, y);
      p.Text(k == 0 ? Tick(frac) : absl::StrFormat("%g\u00b0", -90 + 180 * frac), B.x + B.w + 6 * s,
             y, 0, true);
    }
    p.Text(k == 0 ? "DoLP" : "AoP", B.x + B.w / 2, B.y - 16 * s, 0.5);
  }
  p.Colour(kNoLight);
  cairo_rectangle(cr, R.x, R.y + R.h - 12 * s, 10 * s, 10 * s);
  cairo_fill(cr);
  p.Colour(0.3, 0.3, 0.3);
  p.Font(10);
  p.Text(absl::StrFormat("no light; AoP grey where DoLP < %g. Stokes frames s/p of the plane "
                         "holding the normal and the exit; bins weighted by CIE Y (D65)",
                         kAopMinDolp),
         R.x + 16 * s, R.y + R.h - 3 * s);
}

void DrawTitle(Painter& p, const PlotData& d, const Rect& T) {
  const double s = p.s();
  p.Colour(0.05, 0.05, 0.05);
  p.Font(19, true);
  p.Text(p.Fit(absl::StrFormat("%s \u2014 light at \u03b8i = %g\u00b0, \u03c6i = %g\u00b0%s",
                               d.material.empty() ? "(unnamed material)" : d.material, d.theta_deg,
                               d.phi_deg, d.interpolated ? " (between sampled directions)" : ""),
               T.w),
         T.x, T.y + 19 * s);
  p.Font(11.5);
  p.Colour(0.25, 0.25, 0.25);
  p.Text(p.Fit(d.description, T.w), T.x, T.y + 37 * s);
  p.Text(p.Fit(d.plan, T.w), T.x, T.y + 53 * s);
}

void Draw(cairo_t* cr, const PlotData& d, const PlotLayout& L) {
  Painter p(cr, L.scale);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  DrawTitle(p, d, L.title);
  DrawSlice(p, d, L);
  DrawAlbedo(p, d, L.albedo_panel);
  DrawMap(p, d, L);
  if (d.polarization) DrawPolarization(p, d, L);
}

absl::Status CairoError(cairo_status_t status, const std::string& path) {
  return absl::InternalError(
      absl::StrCat("cannot write ", path, ": ", cairo_status_to_string(status)));
}

}  // namespace

double PolarRadius(const PolarAxes& a, double f) {
  if (a.log_scale) {
    if (!(f > a.r_min)) return 0;
    return a.radius * std::log10(f / a.r_min) / std::log10(a.r_max / a.r_min);
  }
  return a.radius * std::max(f, 0.0) / a.r_max;
}

void PolarPoint(const PolarAxes& a, double angle_deg, double f, double* x, double* y) {
  const double r = PolarRadius(a, f), t = Radians(angle_deg);
  *x = a.cx + r * std::sin(t);
  *y = a.cy - r * std::cos(t);
}

PlotLayout ComputeLayout(const PlotData& d, int width, int height) {
  if (d.polarization) {
    // The plot's panels in the top two thirds, (d) and (e) side by side in the band under them.
    PlotData plain = d;
    plain.polarization = false;
    const int band = height / 3;
    PlotLayout L = ComputeLayout(plain, width, height - band);
    L.height = height;
    const double s = L.scale, m = 16 * s;
    L.polar_panel = {m, double(height - band), width - 2 * m, band - m};
    const Rect& P = L.polar_panel;
    const double head = 26 * s + 18 * s, foot = 18 * s;
    L.polar_radius =
        std::max(10.0, std::min((P.w / 2 - 150 * s) / 2, (P.h - head - foot - 10 * s) / 2));
    L.polar_cy = P.y + head + L.polar_radius;
    L.dolp_cx = P.x + 60 * s + L.polar_radius;
    L.aop_cx = P.x + P.w / 2 + 60 * s + L.polar_radius;
    const double bh = 1.5 * L.polar_radius;
    L.dolp_bar = {L.dolp_cx + L.polar_radius + 62 * s, L.polar_cy - bh / 2, 14 * s, bh};
    L.aop_bar = {L.aop_cx + L.polar_radius + 62 * s, L.polar_cy - bh / 2, 14 * s, bh};
    return L;
  }
  PlotLayout L;
  L.width = width, L.height = height;
  const double s = std::min(width / 1200.0, height / 800.0);
  L.scale = s;
  const double m = 16 * s;
  L.title = {m, m, width - 2 * m, 58 * s};
  const double top = m + 70 * s, bottom = height - m;
  const double split = 0.54 * width;
  const double rx = split + 0.5 * m, rw = width - m - rx, lw = split - 1.5 * m;

  // (a): room for the panel title and side notes above (40), the angle labels and the light's
  // arrow (46); below: ring values and the axis title (44 for a semicircle, 70 for a circle),
  // then the legend.
  PolarAxes& A = L.polar;
  A.log_scale = d.log_scale;
  A.full_circle = d.has_transmission;
  const double peak = SliceMax(d);
  if (d.log_scale) {
    A.r_max = peak > 0 ? std::pow(10.0, std::ceil(std::log10(peak) - 1e-9)) : 1;
    A.r_min = d.log_floor > 0 && d.log_floor < A.r_max ? d.log_floor : A.r_max * 1e-4;
  } else {
    const double step = NiceStep(peak > 0 ? peak : 1, 4);
    A.r_max = std::max(step, std::ceil((peak > 0 ? peak : 1) / step - 1e-9) * step);
  }
  const int legend_lines = d.curve_bins.size() > 4 ? 2 : 1;
  const double above = 40 * s + 46 * s, side = 40 * s, legend = legend_lines * 18 * s + 12 * s;
  const double below = (A.full_circle ? 70 * s : 44 * s) + legend;
  const double total = bottom - top;
  if (A.full_circle) {
    // A full circle takes the left column; albedo and map share the right one.
    L.slice_panel = {m, top, lw, total};
    A.radius = std::max(10.0, std::min(lw / 2 - side - 30 * s, (total - above - below) / 2));
    const double ah = 0.46 * total;
    L.albedo_panel = {rx, top, rw, ah};
    L.map_panel = {rx, top + ah + m, rw, bottom - (top + ah + m)};
  } else {
    // A semicircle is twice as wide as high: the albedo goes under it, the map gets the right
    // column to itself.
    A.radius = std::max(10.0, std::min(lw / 2 - side, 0.64 * total - above - below));
    const double ah = above + A.radius + below;
    L.slice_panel = {m, top, lw, ah};
    L.albedo_panel = {m, top + ah + m, lw, bottom - (top + ah + m)};
    L.map_panel = {rx, top, rw, total};
  }
  const Rect& P = L.slice_panel;
  const double spare = std::max(0.0, P.h - above - below - (A.full_circle ? 2 : 1) * A.radius);
  A.cx = P.x + P.w / 2;
  A.cy = P.y + above + spare * 0.35 + A.radius;
  L.legend_y = A.cy + (A.full_circle ? A.radius + 70 * s : 44 * s) + 14 * s;

  // (c): the disc below the panel title; the scale bar right of it in a short panel, below it in
  // a tall one; the notes under everything.
  const Rect& M = L.map_panel;
  const double head = 26 * s + 18 * s, notes = 44 * s;
  L.map_bar_below = M.h - head - notes - 70 * s > M.w - 60 * s;
  if (L.map_bar_below) {
    L.map_radius = std::max(10.0, std::min((M.w - 100 * s) / 2, (M.h - head - notes - 80 * s) / 2));
    L.map_cx = M.x + M.w / 2;
  } else {
    L.map_radius =
        std::max(10.0, std::min((M.w - 130 * s - 60 * s) / 2, (M.h - head - notes - 20 * s) / 2));
    L.map_cx = M.x + 50 * s + L.map_radius;
  }
  L.map_cy = M.y + head + L.map_radius;
  if (L.map_bar_below) {
    const double bw = 1.4 * L.map_radius;
    L.map_bar = {L.map_cx - bw / 2, L.map_cy + L.map_radius + 30 * s, bw, 12 * s};
  } else {
    const double bh = 1.5 * L.map_radius;
    L.map_bar = {L.map_cx + L.map_radius + 62 * s, L.map_cy - bh / 2, 14 * s, bh};
  }
  return L;
}

absl::StatusOr<ImageFormat> FormatForPath(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  const std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash)
                              ? ""
                              : absl::AsciiStrToLower(path.substr(dot));
  if (ext == ".png") return ImageFormat::kPng;
  if (ext == ".svg") return ImageFormat::kSvg;
  return absl::InvalidArgumentError(absl::StrCat("-o ", path, ": unknown image format '",
                                                 ext.empty() ? "(no extension)" : ext,
                                                 "'; the file name must end in .png or .svg"));
}

absl::Status DrawPlot(const PlotData& d, int width, int height, const std::string& path) {
  absl::StatusOr<ImageFormat> format = FormatForPath(path);
  if (!format.ok()) return format.status();
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    return absl::InvalidArgumentError(
        absl::StrCat("--size: width and height must be in [1, 16384], got ", width, "x", height));
  }
  const PlotLayout layout = ComputeLayout(d, width, height);
  cairo_surface_t* surface = *format == ImageFormat::kPng
                                 ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height)
                                 : cairo_svg_surface_create(path.c_str(), width, height);
  std::unique_ptr<cairo_surface_t, void (*)(cairo_surface_t*)> guard(surface,
                                                                     cairo_surface_destroy);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    return CairoError(cairo_surface_status(surface), path);
  }
  cairo_t* cr = cairo_create(surface);
  Draw(cr, d, layout);
  const cairo_status_t drawn = cairo_status(cr);
  cairo_destroy(cr);
  if (drawn != CAIRO_STATUS_SUCCESS) return CairoError(drawn, path);
  if (*format == ImageFormat::kPng) {
    const cairo_status_t w = cairo_surface_write_to_png(surface, path.c_str());
    if (w != CAIRO_STATUS_SUCCESS) return CairoError(w, path);
  } else {
    cairo_surface_finish(surface);  // the SVG is written here
    if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
      return CairoError(cairo_surface_status(surface), path);
    }
  }
  return absl::OkStatus();
}

}  // namespace gonio::client::plot
