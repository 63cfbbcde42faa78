// The RGL .bsdf writer: Dupuy & Jakob, "An adaptive parameterization for efficient material
// acquisition and rendering" (SIGGRAPH Asia 2018), as the format's published field list states
// it (Mitsuba's tensor_file container; shared/formats.md):
//   1. the NDF D from the backscattered BRDF f(w, w) by power iteration (their section 4:
//      f(w, w) = F D(w) / (4 cos(theta) sigma(w)) with Smith's G1 = cos(theta) / sigma(w), so D is
//      the fixed point of D(w) ~ f(w, w) cos(theta) sigma[D](w), normalised to int D cos = 1);
//   2. the projected area sigma(w) = int D(m) <w . m> dm by quadrature on the NDF's grid;
//   3. per sampled incident direction the visible-normal density D_wi(m) = <wi . m> D(m) /
//      sigma(wi) tabulated on the square u = sqrt(2 theta / pi), v = (phi + pi) / (2 pi), times
//      the square's Jacobian 2 pi^2 u sin(theta), and its 2D marginal/conditional warp;
//   4. the spectra stored on the warp's sample square: at each vertex s, the half vector m the
//      warp takes s to, wo the reflection of wi about m, and S = f(wi, wo) cos(theta_o) 4
//      sigma(wi) / D(m), so that a reader's S D(m) / (4 sigma(wi)) is f cos(theta_o)
//      (jacobian = 1) and its f is S D / (4 sigma cos(theta_o)).
// Every f comes from storage::BrdfQuery::Evaluate, i.e. `gonio eval`.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "export.h"
#include "export_util.h"
#include "marginal2d.h"

namespace gonio::exports {
namespace {

using internal::F32Field;
using internal::kFloat32;
using internal::kUInt8;
using internal::TensorField;
using internal::TensorFile;

constexpr double kHalfPi = kPi / 2;
double UToTheta(double u) { return u * u * kHalfPi; }
double VToPhi(double v) { return (2 * v - 1) * kPi; }
double ThetaToU(double theta) { return std::sqrt(std::max(0.0, theta) / kHalfPi); }
double PhiToV(double phi) { return (phi + kPi) / (2 * kPi); }
Vec3 Spherical(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// A W x H grid of vertex values on the unit square, data[y * W + x], interpolated bilinearly
// (how the format's readers evaluate `ndf` and `sigma`).
struct Grid {
  int w = 0, h = 0;
  std::vector<double> v;
  double Eval(double u, double vv) const {
    const double fx = std::clamp(u, 0.0, 1.0) * (w - 1), fy = std::clamp(vv, 0.0, 1.0) * (h - 1);
    const int x = std::min(int(fx), w - 2), y = std::min(int(fy), h - 2);
    const double tx = fx - x, ty = fy - y;
    return (1 - ty) * ((1 - tx) * v[y * w + x] + tx * v[y * w + x + 1]) +
           ty * ((1 - tx) * v[(y + 1) * w + x] + tx * v[(y + 1) * w + x + 1]);
  }
};

}  // namespace

absl::Status WriteRgl(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                      const Options& options, const std::string& path) {
  const int n = std::max(8, options.rgl_ndf_resolution);
  const int m = std::max(8, options.rgl_warp_resolution);
  const int bins = query.bins();
  absl::StatusOr<std::vector<client::Xyz>> weights = internal::XyzWeights(db.sphere);
  if (!weights.ok()) return weights.status();
  auto luminance_of = [&](const double* s) { return internal::ToXyz(*weights, s).y; };
  // The file's theta_i: the sampled thetas, with slices added between them (evaluated through
  // the query's own interpolation over incident direction, paper 3.4) so that no gap exceeds
  // rgl_theta_step_deg; a reader interpolating linearly between slices then follows the
  // query's interpolation, which moves the lobe with the mirror direction.
  std::vector<double> thetas;
  {
    const std::vector<double> sampled = internal::SampledThetas(db.sphere);
    for (size_t i = 0; i < sampled.size(); ++i) {
      thetas.push_back(sampled[i]);
      if (i + 1 == sampled.size()) break;
      const double gap = sampled[i + 1] - sampled[i];
      const int parts =
          std::max(1, int(std::ceil(gap / std::max(0.1, options.rgl_theta_step_deg) - 1e-9)));
      for (int k = 1; k < parts; ++k) thetas.push_back(sampled[i] + gap * k / parts);
    }
  }
  const std::vector<double> phis = internal::SampledPhis(db.sphere);
  const bool isotropic = phis.size() <= 1;

  // 1. The backscattered BRDF's luminance on the NDF grid. Beyond the sampled thetas (and at the
  // horizon) the incident direction is clamped into the sampled range: the tail is continued from
  // the largest sampled theta.
  std::vector<Vec3> dirs(size_t(n) * n);
  std::vector<double> weight(size_t(n) * n), cos_theta(size_t(n) * n);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const double u = double(x) / (n - 1), v = double(y) / (n - 1);
      const double theta = UToTheta(u);
      dirs[y * n + x] = Spherical(theta, VToPhi(v));
      cos_theta[y * n + x] = std::cos(theta);
      // Trapezoid weights on the square times its Jacobian: dm = 2 pi^2 u sin(theta) du dv.
      const double tx = (x == 0 || x == n - 1) ? 0.5 : 1.0, ty = (y == 0 || y == n - 1) ? 0.5 : 1.0;
      weight[y * n + x] = tx * ty / (double(n - 1) * (n - 1)) * 2 * kPi * kPi * u * std::sin(theta);
    }
  }
  std::vector<double> back(size_t(n) * n, 0.0);
  const int back_rows = isotropic ? 1 : n;
  internal::ParallelFor(back_rows * n, [&](int k) {
    const int x = k % n, y = k / n;
    const double u = double(x) / (n - 1);
    const double theta = std::min(UToTheta(u), Radians(89.5));
    const Vec3 w = query.ClampIncident(Spherical(theta, VToPhi(double(y) / (n - 1))));
    std::vector<double> f(bins);
    if (query.Evaluate(w, w, f.data()).ok())
      back[y * n + x] = std::max(0.0, luminance_of(f.data()));
  });
  if (isotropic) {
    for (int y = 1; y < n; ++y) std::copy(back.begin(), back.begin() + n, back.begin() + y * n);
  }
  double back_max = *std::max_element(back.begin(), back.end());
  if (!(back_max > 0)) {
    return absl::FailedPreconditionError(
        "rgl: the database reflects nothing back towards the light at any sampled angle, so no "
        "microfacet distribution can be estimated from it");
  }

  // 2. Power iteration for D, sigma by quadrature on the same grid.
  auto sigma_of = [&](const std::vector<double>& d, std::vector<double>* sigma) {
    const int rows = isotropic ? 1 : n;
    internal::ParallelFor(rows * n, [&](int k) {
      double s = 0;
      for (size_t j = 0; j < d.size(); ++j) {
        const double c = Dot(dirs[k], dirs[j]);
        if (c > 0) s += d[j] * c * weight[j];
      }
      (*sigma)[k] = s;
    });
    if (isotropic) {
      for (int y = 1; y < n; ++y)
        std::copy(sigma->begin(), sigma->begin() + n, sigma->begin() + y * n);
    }
  };
  auto normalise = [&](std::vector<double>* d) {
    double total = 0;
    for (size_t j = 0; j < d->size(); ++j) total += (*d)[j] * cos_theta[j] * weight[j];
    if (total > 0)
      for (double& v : *d) v /= total;
  };
  std::vector<double> d(back.size()), sigma(back.size());
  for (size_t j = 0; j < d.size(); ++j) d[j] = back[j] * cos_theta[j] + 1e-12 * back_max;
  normalise(&d);
  for (int it = 0; it < 100; ++it) {
    sigma_of(d, &sigma);
    std::vector<double> next(d.size());
    for (size_t j = 0; j < d.size(); ++j) next[j] = back[j] * cos_theta[j] * sigma[j];
    normalise(&next);
    double change = 0;
    for (size_t j = 0; j < d.size(); ++j) {
      change = std::max(change, std::abs(next[j] - d[j]) / std::max(next[j], 1e-300));
    }
    d.swap(next);
    if (change < 1e-6) break;
  }
  // A floor keeps S = f cos 4 sigma / D finite where the backscatter vanishes but f does not.
  const double d_max = *std::max_element(d.begin(), d.end());
  for (double& v : d) v = std::max(v, 1e-5 * d_max);
  normalise(&d);
  sigma_of(d, &sigma);
  const Grid ndf{n, n, d}, sig{n, n, sigma};

  // 3 and 4: per incident slice the VNDF, its warp, the spectra and their luminance.
  std::vector<double> slice_phi;  // the field's phi_i (radians)
  std::vector<double> eval_phi;   // the azimuth each slice is computed at (degrees)
  if (isotropic) {
    // One slice: readers treat two or fewer phi_i entries as isotropic, measure the half
    // vector's azimuth from wi's, and give a parameter with one value the weight 1 (Mitsuba's
    // and pbrt-v4's Marginal2D / PiecewiseLinear2D), so its value does not matter. (Before
    // issue 26 two identical slices at -pi and pi were written: the same data twice.)
    slice_phi = {0};
    eval_phi = {0};
  } else {
    std::vector<double> p;
    for (double deg : phis) p.push_back(std::remainder(Radians(deg), 2 * kPi));
    std::sort(p.begin(), p.end());
    for (double r : p) {
      slice_phi.push_back(r);
      eval_phi.push_back(Degrees(r));
    }
    slice_phi.push_back(p.front() + 2 * kPi);  // round the circle
    eval_phi.push_back(Degrees(p.front()));
  }
  const size_t nphi = slice_phi.size(), ntheta = thetas.size(), cells = size_t(m) * m;
  // `spectra` per bin, or for the RGB variant `rgb`, 3 channels, in the same layout.
  const size_t channels = options.rgl_rgb ? 3 : size_t(bins);
  absl::StatusOr<std::vector<client::Rgb>> rgb_weights = internal::LinearSrgbWeights(db.sphere);
  if (!rgb_weights.ok()) return rgb_weights.status();
  std::vector<float> vndf(nphi * ntheta * cells), lum(nphi * ntheta * cells),
      spectra(nphi * ntheta * channels * cells);
  for (size_t a = 0; a < nphi; ++a) {
    for (size_t t = 0; t < ntheta; ++t) {
      proto::Direction in;
      in.set_theta_deg(thetas[t]);
      in.set_phi_deg(eval_phi[a]);
      const double phi_i = Radians(eval_phi[a]);
      const Vec3 wi = Spherical(Radians(thetas[t]), phi_i);
      const double sigma_i = sig.Eval(ThetaToU(Radians(thetas[t])), PhiToV(phi_i));
      // The half vector's azimuth on the square: relative to wi's when isotropic.
      const double phi_offset = isotropic ? phi_i : 0.0;
      std::vector<double> density(cells);
      for (int y = 0; y < m; ++y) {
        for (int x = 0; x < m; ++x) {
          const double u = double(x) / (m - 1), v = double(y) / (m - 1);
          const double theta_m = UToTheta(u);
          const Vec3 h = Spherical(theta_m, VToPhi(v) + phi_offset);
          density[y * m + x] = ndf.Eval(u, v) * std::max(0.0, Dot(wi, h)) / sigma_i * 2 * kPi *
                               kPi * u * std::sin(theta_m);
        }
      }
      const internal::Marginal2D warp(m, m, std::move(density));
      const size_t base = (a * ntheta + t) * cells;
      for (size_t k = 0; k < cells; ++k) vndf[base + k] = float(warp.data()[k]);
      std::vector<double> s_all(cells * bins, 0.0);
      // A vertex whose exit lies below the horizon stores 0: S = f cos(theta_o) 4 sigma / D goes
      // to zero at the horizon (masking ends every reflection there), and 0 is the nearest value
      // the format allows (`spectra` must be non-negative: a negative S is returned as negative
      // radiance wherever a reader's bilinear interpolation reaches it above the horizon). The
      // writer before issue 26 stored there the value making the bilinear S reach zero exactly
      // on the horizon, S_A (1 - 1 / t*) along each grid edge from an above-horizon neighbour A,
      // which is negative whenever t* < 1 -- the 1.2% of entries down to -0.35 -- and an
      // above-horizon S is clamped at 0 as well (the query's f is not negative, so that clamp
      // only guards rounding). What 0 costs: in a grid cell the horizon cuts, a reader's S falls
      // linearly to 0 at the below-horizon vertex rather than at the horizon, so f cos(theta_o)
      // (what Mitsuba's `measured` returns) runs a little high just above the horizon, bounded;
      // a reader dividing by cos(theta_o) for f (pbrt-v4) sees it grow there as 1 / cos.
      internal::ParallelFor(int(cells), [&](int k) {
        const int x = k % m, y = k / m;
        const auto [um, vm] = warp.Sample(double(x) / (m - 1), double(y) / (m - 1));
        const Vec3 h = Spherical(UToTheta(um), VToPhi(vm) + phi_offset);
        const Vec3 wo = h * (2 * Dot(wi, h)) - wi;
        if (wo.z <= 1e-9) return;
        std::vector<double> f(bins);
        if (!query.Evaluate(in, Normalize(wo), f.data()).ok()) return;
        const double scale = Normalize(wo).z * 4 * sigma_i / ndf.Eval(um, vm);
        for (int b = 0; b < bins; ++b) s_all[size_t(k) * bins + b] = std::max(0.0, f[b] * scale);
      });
      for (size_t k = 0; k < cells; ++k) {
        lum[base + k] = float(std::max(0.0, luminance_of(&s_all[k * bins])));
        if (options.rgl_rgb) {
          // Linear sRGB; a spectrum outside the sRGB gamut has a negative component, clamped to
          // 0 (it loses some saturation; a renderer's RGB reflectance cannot be negative).
          const client::Rgb c = internal::ToRgb(*rgb_weights, &s_all[k * bins]);
          const double rgb[3] = {c.r, c.g, c.b};
          for (int ch = 0; ch < 3; ++ch) {
            spectra[((a * ntheta + t) * 3 + ch) * cells + k] = float(std::max(0.0, rgb[ch]));
          }
        } else {
          for (int b = 0; b < bins; ++b) {
            spectra[((a * ntheta + t) * bins + b) * cells + k] = float(s_all[k * bins + b]);
          }
        }
      }
    }
  }

  auto to_f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  std::vector<double> theta_rad, wavelengths(query.wavelength_nm());
  for (double t : thetas) theta_rad.push_back(Radians(t));
  const std::string description = absl::StrCat(db.material.name(), ": ", db.material.description(),
                                               " (exported by gonio; reflection only, front side",
                                               options.rgl_rgb ? "; linear sRGB, D65" : "", ")");
  std::vector<TensorField> fields;
  fields.push_back({"description", kUInt8, {description.size()}, description});
  fields.push_back({"jacobian", kUInt8, {1}, std::string(1, '\1')});
  fields.push_back(F32Field("theta_i", {ntheta}, to_f32(theta_rad)));
  fields.push_back(F32Field("phi_i", {nphi}, to_f32(slice_phi)));
  // Mitsuba 3 takes a file with `wavelengths` for spectral variants only and one without it, with
  // `rgb` [phi_i, theta_i, 3, H, W], for RGB variants only (measured.cpp: has_field
  // ("wavelengths")); so the RGB variant is a file of its own.
  if (!options.rgl_rgb) {
    fields.push_back(F32Field("wavelengths", {uint64_t(bins)}, to_f32(wavelengths)));
  }
  fields.push_back(F32Field("ndf", {uint64_t(n), uint64_t(n)}, to_f32(d)));
  fields.push_back(F32Field("sigma", {uint64_t(n), uint64_t(n)}, to_f32(sigma)));
  fields.push_back(F32Field("vndf", {nphi, ntheta, uint64_t(m), uint64_t(m)}, vndf));
  fields.push_back(F32Field("luminance", {nphi, ntheta, uint64_t(m), uint64_t(m)}, lum));
  fields.push_back(F32Field(options.rgl_rgb ? "rgb" : "spectra",
                            {nphi, ntheta, uint64_t(channels), uint64_t(m), uint64_t(m)}, spectra));
  return internal::WriteFileBytes(path, TensorFile(fields));
}

}  // namespace gonio::exports
