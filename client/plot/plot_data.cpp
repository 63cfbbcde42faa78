// The numbers of a plot: BRDF values through storage::BrdfQuery (as `gonio eval` gives them),
// the albedo and its Monte Carlo error, and colours through client/colour.
#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "plot.h"

namespace gonio::client::plot {
namespace {

using storage::BrdfQuery;

std::vector<proto::WavelengthBin> BinsOf(const proto::BrdfSphere& sphere) {
  proto::SamplingPlan p;
  p.set_wavelengths(uint32_t(sphere.wavelength_nm_size()));
  p.set_min_nm(sphere.min_nm());
  p.set_max_nm(sphere.max_nm());
  return proto::WavelengthBins(p);
}

Xyz XyzOf(const std::vector<Xyz>& w, const std::vector<double>& f, double scale = 1) {
  Xyz c;
  for (size_t b = 0; b < w.size() && b < f.size(); ++b) {
    c.x += scale * f[b] * w[b].x;
    c.y += scale * f[b] * w[b].y;
    c.z += scale * f[b] * w[b].z;
  }
  return c;
}

Rgb Encode(Rgb c) { return {SrgbEncode(c.r), SrgbEncode(c.g), SrgbEncode(c.b)}; }

// The hue of a spectrum at full brightness: its linear sRGB with negative components (out of
// gamut) set to zero, divided by the largest. Grey for a spectrum with no light.
Rgb Chromatic(const Xyz& xyz) {
  Rgb c = XyzToLinearSrgb(xyz);
  c = {std::max(c.r, 0.0), std::max(c.g, 0.0), std::max(c.b, 0.0)};
  const double m = std::max({c.r, c.g, c.b});
  if (!(m > 0)) return {0.5, 0.5, 0.5};
  return Encode({c.r / m, c.g / m, c.b / m});
}

std::string Fmt(double d) { return absl::StrFormat("%g", d); }

std::string PlanLine(const proto::SamplingPlan& plan, const proto::BrdfSphere& sphere) {
  std::vector<std::string> thetas, phis;
  for (double t : plan.theta_deg()) thetas.push_back(Fmt(t));
  for (double p : plan.phi_deg()) phis.push_back(Fmt(p));
  if (phis.empty()) phis.push_back("0");
  const uint64_t rays = sphere.incident_size() ? sphere.incident(0).rays() : 0;
  return absl::StrCat("sampled \u03b8i ", absl::StrJoin(thetas, ", "), "\u00b0, \u03c6i ",
                      absl::StrJoin(phis, ", "), "\u00b0; ", rays, " rays per direction; ",
                      sphere.wavelength_nm_size(), " bins over ", Fmt(sphere.min_nm()), "\u2013",
                      Fmt(sphere.max_nm()), " nm");
}

// The interpolation weight of every sampled direction at (theta, phi), read off ComputeAlbedo
// itself: a sphere whose sample k holds one record with a one-hot "spectrum" e_k has albedo
// sum_k w_k e_k, i.e. the weights. So the error bars follow whatever ComputeAlbedo's
// interpolation does (3.4), with nothing duplicated here.
absl::StatusOr<std::vector<double>> InterpolationWeights(const proto::BrdfSphere& sphere,
                                                         double theta, double phi) {
  proto::BrdfSphere w;
  const int n = sphere.incident_size();
  for (int k = 0; k < n; ++k) w.add_wavelength_nm(k);
  w.set_min_nm(0);
  w.set_max_nm(n);
  w.set_ambient_index(sphere.ambient_index());
  w.set_backing_index(sphere.backing_index());
  for (int k = 0; k < n; ++k) {
    proto::IncidentSample* s = w.add_incident();
    *s->mutable_incident() = sphere.incident(k).incident();
    s->set_frame(sphere.incident(k).frame());
    s->set_rays(sphere.incident(k).rays());
    proto::CellRecord* r = s->add_records();
    for (int b = 0; b < n; ++b) r->add_ratio(b == k ? 1.0 : 0.0);
  }
  absl::StatusOr<storage::Albedo> a = storage::ComputeAlbedo(w, theta, phi);
  if (!a.ok()) return a.status();
  return a->reflectance;
}

}  // namespace

absl::StatusOr<PlotData> ComputePlotData(const BrdfQuery& query, const proto::Material& material,
                                         const proto::SamplingPlan& plan,
                                         const PlotRequest& request) {
  const proto::BrdfSphere& sphere = query.sphere();
  if (!(request.slice_step_deg >= 0.1 && request.slice_step_deg <= 30)) {
    return absl::InvalidArgumentError(
        absl::StrCat("slice step: must be in [0.1, 30] degrees, got ", request.slice_step_deg));
  }
  if (request.map_grid < 4 || request.map_grid > 512) {
    return absl::InvalidArgumentError(
        absl::StrCat("map grid: must be in [4, 512] cells, got ", request.map_grid));
  }
  if (!std::isfinite(request.theta_deg) || !std::isfinite(request.phi_deg)) {
    return absl::InvalidArgumentError("--theta/--phi: must be finite");
  }
  const Vec3 in = DirectionFromAngles(request.theta_deg, request.phi_deg);
  if (absl::Status s = query.CheckIncident(in); !s.ok()) return s;
  const int bins = query.bins();
  if (bins == 0) return absl::FailedPreconditionError("the database has no wavelength bins");
  if (request.polarization && !query.polarimetric()) {
    return absl::InvalidArgumentError(
        "--polarization: the database holds no Mueller matrices; run its plan with "
        "--polarimetric (gonio run MATERIAL --polarimetric ...)");
  }
  absl::StatusOr<std::vector<Xyz>> weights = XyzWeightsD65(BinsOf(sphere));
  if (!weights.ok()) return weights.status();

  PlotData d;
  d.material = material.name();
  d.description = material.description();
  d.plan = PlanLine(plan, sphere);
  d.theta_deg = request.theta_deg;
  d.phi_deg = request.phi_deg;
  d.interpolated = !storage::FindIncident(sphere, request.theta_deg, request.phi_deg).ok();
  d.wavelength_nm = query.wavelength_nm();
  d.min_nm = sphere.min_nm();
  d.max_nm = sphere.max_nm();
  d.log_scale = request.log_scale;
  d.polarization = request.polarization;
  std::vector<double> mueller(16 * size_t(bins));
  auto polarize = [&](double theta_o, double phi_o, Polarization* out) -> absl::Status {
    if (!request.polarization) return absl::OkStatus();
    if (absl::Status s = query.EvaluateMueller(storage::AnglesOf(in),
                                               DirectionFromAngles(theta_o, phi_o), mueller.data());
        !s.ok()) {
      return s;
    }
    // The first column (natural light in), its bins weighted as the luminance's.
    double s0 = 0, s1 = 0, s2 = 0;
    for (int b = 0; b < bins; ++b) {
      const double w = (*weights)[size_t(b)].y;
      s0 += w * mueller[16 * size_t(b)];
      s1 += w * mueller[16 * size_t(b) + 4];
      s2 += w * mueller[16 * size_t(b) + 8];
    }
    out->lit = s0 > 0;
    out->dolp = out->lit ? std::min(1.0, std::hypot(s1, s2) / s0) : 0.0;
    out->aop_deg = out->lit ? gonio::Degrees(0.5 * std::atan2(s2, s1)) : 0.0;
    if (out->aop_deg <= -90) out->aop_deg += 180;
    return absl::OkStatus();
  };

  // Curves: the bins holding the requested wavelengths, or five spread over the spectrum.
  const double width = (d.max_nm - d.min_nm) / bins;
  if (request.wavelengths_nm.empty()) {
    const int n = std::min(bins, 5);
    for (int k = 0; k < n; ++k) d.curve_bins.push_back(int((k + 0.5) * bins / n));
  }
  for (double nm : request.wavelengths_nm) {
    if (!(nm >= d.min_nm && nm <= d.max_nm)) {
      return absl::InvalidArgumentError(absl::StrCat("--wavelengths-nm: ", nm,
                                                     " nm is outside the database's bins (",
                                                     d.min_nm, "-", d.max_nm, " nm)"));
    }
    const int b = std::min(bins - 1, int((nm - d.min_nm) / width));
    if (std::find(d.curve_bins.begin(), d.curve_bins.end(), b) == d.curve_bins.end()) {
      d.curve_bins.push_back(b);
    }
  }

  for (const proto::IncidentSample& s : sphere.incident()) {
    for (const proto::CellRecord& r : s.records()) {
      d.has_transmission |= r.transmitted();
      d.has_variance |= r.variance_size() > 0;
    }
  }

  // (a) The plane of incidence: phi_i + 180 on the positive side, phi_i on the negative one.
  const double step = request.slice_step_deg;
  const double limit = d.has_transmission ? 180.0 : 90.0 - 0.5 * step;
  const int steps = int(std::floor(limit / step + 1e-9));
  std::vector<double> f(bins);
  auto fill = [&](double theta_o, double phi_o, std::vector<double>* value) -> absl::Status {
    if (absl::Status s = query.Evaluate(in, DirectionFromAngles(theta_o, phi_o), f.data());
        !s.ok()) {
      return s;
    }
    *value = f;
    return absl::OkStatus();
  };
  const double mirror_phi = std::fmod(request.phi_deg + 180.0, 360.0);
  const double light_phi = std::fmod(std::fmod(request.phi_deg, 360.0) + 360.0, 360.0);
  std::vector<double> angles;
  for (int k = -steps; k <= steps; ++k) angles.push_back(k * step);
  if (std::find(angles.begin(), angles.end(), request.theta_deg) == angles.end()) {
    angles.insert(std::upper_bound(angles.begin(), angles.end(), request.theta_deg),
                  request.theta_deg);
  }
  for (size_t k = 0; k < angles.size(); ++k) {
    const double angle = angles[k];
    if (!d.has_transmission && std::abs(angle) >= 90.0) continue;
    if (std::abs(angle) == 90.0) continue;  // the horizon itself: neither BRDF nor BTDF
    if (angle <= -180.0) continue;          // -180 is +180
    SlicePoint p;
    p.angle_deg = angle;
    p.theta_deg = std::abs(angle);
    p.phi_deg = angle >= 0 ? mirror_phi : light_phi;
    if (p.theta_deg == 0 || p.theta_deg == 180) p.phi_deg = mirror_phi;
    if (absl::Status s = fill(p.theta_deg, p.phi_deg, &p.value); !s.ok()) return s;
    const Xyz xyz = XyzOf(*weights, p.value);
    p.luminance = xyz.y;
    p.colour = Chromatic(xyz);
    if (angle == request.theta_deg) {
      if (absl::Status s = polarize(p.theta_deg, p.phi_deg, &p.polar); !s.ok()) return s;
      d.mirror = p;
    }
    d.slice.push_back(std::move(p));
  }

  // The spike: points near the mirror far brighter than the rest of the reflected slice.
  {
    const double near = std::max(kSpikeHalfWidthDeg, 2 * step);
    auto is_near = [&](const SlicePoint& p) {
      return std::abs(p.angle_deg) < 90 && std::abs(p.angle_deg - request.theta_deg) <= near;
    };
    double elsewhere = 0;
    for (const SlicePoint& p : d.slice) {
      if (std::abs(p.angle_deg) < 90 && !is_near(p)) elsewhere = std::max(elsewhere, p.luminance);
    }
    if (elsewhere > 0) {
      for (SlicePoint& p : d.slice) {
        if (!is_near(p) || !(p.luminance > kSpikeRatio * elsewhere)) continue;
        p.spike = true;
        if (!d.spike || p.luminance > d.spike_luminance) {
          d.spike_luminance = p.luminance;
          d.spike_angle_deg = p.angle_deg;
        }
        d.spike = true;
        for (int b : d.curve_bins) d.spike_max_value = std::max(d.spike_max_value, p.value[b]);
      }
    }
  }
  // The log floor, from the values the slice draws.
  {
    std::vector<double> drawn;
    for (const SlicePoint& p : d.slice) {
      if (p.spike) continue;
      if (p.luminance > 0) drawn.push_back(p.luminance);
      for (int b : d.curve_bins) {
        if (p.value[b] > 0) drawn.push_back(p.value[b]);
      }
    }
    std::sort(drawn.begin(), drawn.end());
    const double peak = drawn.empty() ? 0.0 : drawn.back();
    if (request.log_floor != 0) {
      if (!(request.log_floor > 0) || !(request.log_floor < peak)) {
        return absl::InvalidArgumentError(
            absl::StrCat("--floor: must be positive and below the slice's largest value (", peak,
                         " /sr), got ", request.log_floor));
      }
      d.log_floor = request.log_floor;
    } else if (peak > 0) {
      const double p05 = drawn[size_t(0.05 * (drawn.size() - 1))];
      const double top = std::pow(10.0, std::ceil(std::log10(peak) - 1e-9));
      d.log_floor = std::max(std::pow(10.0, std::floor(std::log10(p05) + 1e-9)), top * 1e-8);
      if (!(d.log_floor < peak)) d.log_floor = top * 1e-4;
    }
  }

  // (b) Albedo and its error.
  absl::StatusOr<storage::Albedo> albedo = query.AlbedoAt(in);
  if (!albedo.ok()) return albedo.status();
  d.reflectance = albedo->reflectance;
  d.transmittance = albedo->transmittance;
  absl::StatusOr<std::vector<double>> w =
      InterpolationWeights(sphere, request.theta_deg, request.phi_deg);
  if (!w.ok()) return w.status();
  d.reflectance_sigma.assign(bins, 0.0);
  d.transmittance_sigma.assign(bins, 0.0);
  for (int k = 0; k < sphere.incident_size(); ++k) {
    const double wk = (*w)[k];
    if (wk == 0) continue;
    std::vector<double> var[2] = {std::vector<double>(bins), std::vector<double>(bins)};
    for (const proto::CellRecord& r : sphere.incident(k).records()) {
      for (int b = 0; b < bins && b < r.variance_size(); ++b) {
        var[r.transmitted() ? 1 : 0][b] += r.variance(b);
      }
    }
    for (int b = 0; b < bins; ++b) {
      d.reflectance_sigma[b] += wk * wk * var[0][b];
      d.transmittance_sigma[b] += wk * wk * var[1][b];
    }
  }
  for (int b = 0; b < bins; ++b) {
    d.reflectance_sigma[b] = std::sqrt(d.reflectance_sigma[b]);
    d.transmittance_sigma[b] = std::sqrt(d.transmittance_sigma[b]);
  }
  {
    const Rgb c = XyzToLinearSrgb(XyzOf(*weights, d.reflectance));
    d.albedo_colour = Encode(c);
  }

  // (c) The hemisphere, seen from above with the light's azimuth to the left (as in (a)):
  // picture angle psi = phi - phi_i + 180, counter-clockwise from the right; radius theta / 90.
  const int n = request.map_grid;
  d.map_grid = n;
  std::vector<double> peaks;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double u = (i + 0.5) * 2.0 / n - 1.0, v = 1.0 - (j + 0.5) * 2.0 / n;
      const double rho = std::hypot(u, v);
      // Cells the rim cuts are drawn too (the picture clips them), at most half a cell's
      // theta inside the horizon.
      if (rho >= 1.0 + std::sqrt(2.0) / n) continue;
      MapCell c;
      c.i = i, c.j = j;
      c.theta_deg = std::min(90.0 * rho, 90.0 - 45.0 / n);
      double phi = gonio::Degrees(std::atan2(v, u)) + request.phi_deg - 180.0;
      phi = std::fmod(std::fmod(phi, 360.0) + 360.0, 360.0);
      c.phi_deg = phi;
      if (absl::Status s = fill(c.theta_deg, c.phi_deg, &c.value); !s.ok()) return s;
      if (absl::Status s = polarize(c.theta_deg, c.phi_deg, &c.polar); !s.ok()) return s;
      const Xyz xyz = XyzOf(*weights, c.value);
      c.luminance = xyz.y;
      const Rgb lin = XyzToLinearSrgb(xyz);
      peaks.push_back(std::max({lin.r, lin.g, lin.b}));
      d.map.push_back(std::move(c));
    }
  }
  // Display scale: the 98th percentile of the cells' brightest linear component goes to 1, so a
  // specular peak saturates but the rest keeps its hue.
  std::sort(peaks.begin(), peaks.end());
  const double top = peaks.empty() ? 0.0 : peaks[size_t(0.98 * (peaks.size() - 1))];
  const double highest = peaks.empty() ? 0.0 : peaks.back();
  d.map_scale = top > 0 ? 1.0 / top : highest > 0 ? 1.0 / highest : 1.0;
  double brightest = 0;
  for (const MapCell& c : d.map) brightest = std::max(brightest, c.luminance);
  // --polarization: a cell as dark as the power map's black says nothing of polarization.
  for (MapCell& c : d.map) c.polar.lit &= c.luminance > kPolarDark * brightest;
  d.mirror_peak = d.mirror.luminance > 1.5 * brightest;
  Xyz sum;
  for (MapCell& c : d.map) {
    Rgb lin = XyzToLinearSrgb(XyzOf(*weights, c.value, d.map_scale));
    c.colour = Encode(lin);  // SrgbEncode clamps to [0, 1]
    const Xyz x = XyzOf(*weights, c.value);
    sum.x += x.x, sum.y += x.y, sum.z += x.z;
  }
  // The colour bar in the map's mean chromaticity (out-of-gamut parts dropped, as Chromatic).
  {
    Rgb c = XyzToLinearSrgb(sum);
    c = {std::max(c.r, 0.0), std::max(c.g, 0.0), std::max(c.b, 0.0)};
    const double m = std::max({c.r, c.g, c.b});
    d.bar_colour = m > 0 ? Rgb{c.r / m, c.g / m, c.b / m} : Rgb{1, 1, 1};
    // Y of linear sRGB (IEC 61966-2-1: the middle row of its matrix).
    const double y = 0.2126 * d.bar_colour.r + 0.7152 * d.bar_colour.g + 0.0722 * d.bar_colour.b;
    d.bar_max_luminance = y / d.map_scale;
  }
  return d;
}

Rgb DolpColour(const Polarization& p) {
  if (!p.lit) return kNoLight;
  const double g = std::clamp(p.dolp, 0.0, 1.0);
  return {g, g, g};
}

Rgb AopColour(const Polarization& p) {
  if (!p.lit) return kNoLight;
  if (p.dolp < kAopMinDolp) return {0.5, 0.5, 0.5};
  // HSV at S = V = 1, hue 2 aop in degrees (a polarization angle is defined modulo 180).
  double h = std::fmod(2 * p.aop_deg + 360.0, 360.0) / 60.0;
  const int k = int(h) % 6;
  const double f = h - std::floor(h);
  switch (k) {
    case 0:
      return {1, f, 0};
    case 1:
      return {1 - f, 1, 0};
    case 2:
      return {0, 1, f};
    case 3:
      return {0, 1 - f, 1};
    case 4:
      return {f, 0, 1};
    default:
      return {1, 0, 1 - f};
  }
}

}  // namespace gonio::client::plot
