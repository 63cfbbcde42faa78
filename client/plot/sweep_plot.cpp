#include "sweep_plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"
#include "plot.h"

namespace gonio::client::plot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Num(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kNaN; }

// A colour per series index, from a small qualitative palette.
void SetColour(cairo_t* cr, size_t i) {
  static const double kPalette[][3] = {{0.12, 0.47, 0.71}, {1.0, 0.50, 0.05},  {0.17, 0.63, 0.17},
                                       {0.84, 0.15, 0.16}, {0.58, 0.40, 0.74}, {0.55, 0.34, 0.29},
                                       {0.89, 0.47, 0.76}, {0.50, 0.50, 0.50}};
  const double* c = kPalette[i % 8];
  cairo_set_source_rgb(cr, c[0], c[1], c[2]);
}

struct Box {
  double x0, y0, w, h;  // on the page
  double lo_x, hi_x, lo_y, hi_y;
  double X(double v) const { return x0 + w * (v - lo_x) / (hi_x - lo_x); }
  double Y(double v) const { return y0 + h - h * (v - lo_y) / (hi_y - lo_y); }
};

void Range(const std::vector<double>& v, double* lo, double* hi) {
  for (double x : v) {
    if (std::isfinite(x)) {
      *lo = std::min(*lo, x);
      *hi = std::max(*hi, x);
    }
  }
}

void Pad(double* lo, double* hi) {
  if (!(*lo <= *hi)) *lo = 0, *hi = 1;
  if (*hi - *lo < 1e-9) *lo -= 0.5, *hi += 0.5;
  const double p = 0.05 * (*hi - *lo);
  *lo -= p;
  *hi += p;
}

void Frame(cairo_t* cr, const Box& b, const std::string& title, const std::string& xl,
           const std::string& yl) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, b.x0, b.y0, b.w, b.h);
  cairo_stroke(cr);
  cairo_set_font_size(cr, 13);
  cairo_move_to(cr, b.x0, b.y0 - 8);
  cairo_show_text(cr, title.c_str());
  cairo_set_font_size(cr, 11);
  for (int k = 0; k <= 4; ++k) {
    const double vx = b.lo_x + (b.hi_x - b.lo_x) * k / 4, vy = b.lo_y + (b.hi_y - b.lo_y) * k / 4;
    cairo_move_to(cr, b.X(vx) - 12, b.y0 + b.h + 14);
    cairo_show_text(cr, absl::StrFormat("%.4g", vx).c_str());
    cairo_move_to(cr, b.x0 - 48, b.Y(vy) + 4);
    cairo_show_text(cr, absl::StrFormat("%.4g", vy).c_str());
  }
  cairo_move_to(cr, b.x0 + b.w / 2 - 40, b.y0 + b.h + 30);
  cairo_show_text(cr, xl.c_str());
  cairo_move_to(cr, b.x0 + 4, b.y0 + 14);
  cairo_show_text(cr, yl.c_str());
}

void Lines(cairo_t* cr, const Box& b, const std::vector<double>& x, const std::vector<double>& y,
           size_t colour, const std::string& label, double legend_y) {
  SetColour(cr, colour);
  cairo_set_line_width(cr, 2);
  bool pen = false;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      pen = false;
      continue;
    }
    pen ? cairo_line_to(cr, b.X(x[i]), b.Y(y[i])) : cairo_move_to(cr, b.X(x[i]), b.Y(y[i]));
    pen = true;
  }
  cairo_stroke(cr);
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (std::isfinite(x[i]) && std::isfinite(y[i])) {
      cairo_arc(cr, b.X(x[i]), b.Y(y[i]), 3, 0, 2 * M_PI);
      cairo_fill(cr);
    }
  }
  cairo_move_to(cr, b.x0 + b.w + 8, legend_y);
  cairo_show_text(cr, label.c_str());
  cairo_new_path(cr);
}

}  // namespace

absl::StatusOr<SweepPlotData> ReadSweepPlotData(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "sweep.json").string();
  std::ifstream f(path);
  if (!f)
    return absl::NotFoundError(absl::StrCat(path, ": no such file (run gonio sweep -o ", dir, ")"));
  const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not JSON"));
  }
  if (!j.contains("runs") || !j["runs"].is_array() || j["runs"].empty() ||
      !j.contains("parameters") || !j["parameters"].is_array() || j["parameters"].empty()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no runs or parameters"));
  }
  SweepPlotData d;
  d.material = j.value("material", "");
  d.parameter = j["parameters"][0].get<std::string>();
  std::map<std::string, size_t> gloss_at, light_at, traj_at;
  const size_t n = j["runs"].size();
  auto series = [n](std::vector<SweepSeries>* v, std::map<std::string, size_t>* at,
                    const std::string& label) -> SweepSeries& {
    auto it = at->find(label);
    if (it == at->end()) {
      it = at->emplace(label, v->size()).first;
      v->push_back({label, std::vector<double>(n, kNaN)});
    }
    return (*v)[it->second];
  };
  auto trajectory = [&](const std::string& label) -> SweepTrajectory& {
    auto it = traj_at.find(label);
    if (it == traj_at.end()) {
      it = traj_at.emplace(label, d.trajectories.size()).first;
      d.trajectories.push_back({label, std::vector<double>(n, kNaN), std::vector<double>(n, kNaN),
                                std::vector<double>(n, kNaN)});
    }
    return d.trajectories[it->second];
  };
  for (size_t i = 0; i < n; ++i) {
    const nlohmann::json& run = j["runs"][i];
    if (!run.contains("value") || !run["value"].is_number()) {
      return absl::InvalidArgumentError(absl::StrCat(
          path, ": runs[", i, "].value is not a number: ", d.parameter, " cannot be an axis"));
    }
    d.x.push_back(run["value"].get<double>());
    if (!run.contains("measure") || !run["measure"].is_object()) continue;
    const nlohmann::json& m = run["measure"];
    if (m.contains("gloss") && m["gloss"].is_object()) {
      for (const auto& [angle, gu] : m["gloss"].items()) {
        series(&d.gloss, &gloss_at, "gloss " + angle).value[i] = Num(gu);
      }
    }
    auto add_lab = [&](const std::string& label, const nlohmann::json& lab) {
      if (!lab.is_array() || lab.size() != 3) return;
      series(&d.lightness, &light_at, "L* " + label).value[i] = Num(lab[0]);
      SweepTrajectory& t = trajectory(label);
      t.l[i] = Num(lab[0]);
      t.a[i] = Num(lab[1]);
      t.b[i] = Num(lab[2]);
    };
    if (m.contains("multiangle") && m["multiangle"].is_object()) {
      const nlohmann::json& ma = m["multiangle"];
      for (size_t k = 0; k < ma["aspecular_deg"].size() && k < ma["lab"].size(); ++k) {
        add_lab(absl::StrFormat("%g", Num(ma["aspecular_deg"][k])), ma["lab"][k]);
      }
    }
    if (m.contains("specular") && m["specular"].is_array()) {
      for (const nlohmann::json& s : m["specular"]) {
        add_lab(absl::StrFormat("specular %g", Num(s["theta_deg"])), s["lab"]);
      }
    }
  }
  return d;
}

absl::Status DrawSweepPlot(const SweepPlotData& d, int width, int height, const std::string& path) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    return absl::InvalidArgumentError(absl::StrCat("size ", width, "x", height, " out of range"));
  }
  absl::StatusOr<ImageFormat> format = FormatForPath(path);
  if (!format.ok()) return format.status();
  cairo_surface_t* surface = *format == ImageFormat::kPng
                                 ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height)
                                 : cairo_svg_surface_create(path.c_str(), width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  double xlo = 1e300, xhi = -1e300;
  Range(d.x, &xlo, &xhi);
  Pad(&xlo, &xhi);
  const double pw = 0.36 * width, ph = 0.34 * height;
  // Gloss against the parameter.
  double glo = 1e300, ghi = -1e300;
  for (const SweepSeries& s : d.gloss) Range(s.value, &glo, &ghi);
  Pad(&glo, &ghi);
  const Box g{70, 40, pw, ph, xlo, xhi, glo, ghi};
  Frame(cr, g, absl::StrCat(d.material, ": gloss"), d.parameter, "GU");
  for (size_t i = 0; i < d.gloss.size(); ++i) {
    Lines(cr, g, d.x, d.gloss[i].value, i, d.gloss[i].label, g.y0 + 14 + 14 * i);
  }
  // L* against the parameter.
  double llo = 1e300, lhi = -1e300;
  for (const SweepSeries& s : d.lightness) Range(s.value, &llo, &lhi);
  Pad(&llo, &lhi);
  const Box l{70, 40 + ph + 80, pw, ph, xlo, xhi, llo, lhi};
  Frame(cr, l, "CIELAB L* (aspecular or specular angle)", d.parameter, "L*");
  for (size_t i = 0; i < d.lightness.size(); ++i) {
    Lines(cr, l, d.x, d.lightness[i].value, i, d.lightness[i].label, l.y0 + 14 + 14 * i);
  }
  // The a*-b* trajectories, square axes.
  double lo = 1e300, hi = -1e300;
  for (const SweepTrajectory& t : d.trajectories) {
    Range(t.a, &lo, &hi);
    Range(t.b, &lo, &hi);
  }
  Pad(&lo, &hi);
  const double side = std::min(0.34 * width, 0.8 * height);
  const Box ab{0.52 * width + 20, 40, side, side, lo, hi, lo, hi};
  Frame(cr, ab, "CIELAB trajectory over the sweep (first run circled)", "a*", "b*");
  for (size_t i = 0; i < d.trajectories.size(); ++i) {
    const SweepTrajectory& t = d.trajectories[i];
    Lines(cr, ab, t.a, t.b, i, t.label, ab.y0 + 14 + 14 * i);
    if (!t.a.empty() && std::isfinite(t.a[0]) && std::isfinite(t.b[0])) {
      cairo_new_path(cr);  // not from the legend's text
      cairo_arc(cr, ab.X(t.a[0]), ab.Y(t.b[0]), 7, 0, 2 * M_PI);
      cairo_stroke(cr);
    }
  }
  cairo_destroy(cr);
  absl::Status status = absl::OkStatus();
  if (*format == ImageFormat::kPng) {
    const cairo_status_t w = cairo_surface_write_to_png(surface, path.c_str());
    if (w != CAIRO_STATUS_SUCCESS) {
      status = absl::InternalError(absl::StrCat(path, ": ", cairo_status_to_string(w)));
    }
  } else {
    cairo_surface_finish(surface);
    if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
      status = absl::InternalError(
          absl::StrCat(path, ": ", cairo_status_to_string(cairo_surface_status(surface))));
    }
  }
  cairo_surface_destroy(surface);
  return status;
}

}  // namespace gonio::client::plot
