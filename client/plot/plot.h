// `gonio plot`: a BRDF database at one incident direction as a picture (issue 7, item 6).
//
// Three panels, one drawing code for PNG and SVG (cairo):
//   (a) the BRDF (and BTDF when the sphere holds transmitted light) in the plane of incidence as
//       a polar slice, one curve per chosen wavelength bin in that wavelength's colour, plus the
//       luminance Y of the spectrum drawn in the spectrum's own sRGB colour; linear or log radius;
//   (b) the directional-hemispherical albedo spectrum with +-1 sigma error bars from the records'
//       stored Monte Carlo variance;
//   (c) the BRDF over the outgoing hemisphere in true colour (azimuthal equidistant projection,
//       theta proportional to radius), with a grey scale bar for the display scale.
//
// ComputePlotData does the numbers (every value comes from storage::BrdfQuery, as `gonio eval`
// gives it); DrawPlot only draws them, so a test can draw known data and look for its pixels.
#ifndef GONIO_CLIENT_PLOT_PLOT_H_
#define GONIO_CLIENT_PLOT_PLOT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "colour.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/query.h"

namespace gonio::client::plot {

struct PlotRequest {
  double theta_deg = 0, phi_deg = 0;  // incident direction, inside the sampled range
  // Wavelengths of the slice's curves, each taken to the bin that holds it; empty: five bins
  // spread evenly over the spectrum.
  std::vector<double> wavelengths_nm;
  bool log_scale = false;     // the slice's radius in decades
  double log_floor = 0;       // --floor: the log radius's centre value (1/sr); 0: from the data
  double slice_step_deg = 1;  // angular step of the slice (directions at multiples of it)
  int map_grid = 64;          // map cells across the disc's diameter
  // --polarization (issue 32 item 3): the degree and angle of linear polarization over the
  // hemisphere beside the power map. Needs a polarimetric database (--polarimetric).
  bool polarization = false;
};

// What leaves towards one direction for unpolarized incident light: the first column of the
// Mueller BRDF (storage::BrdfQuery::EvaluateMueller), its bins weighted by CIE Y under D65 as
// the luminance is, in the exit's s/p Stokes frame (storage/mueller.h).
struct Polarization {
  bool lit = false;    // some light leaves there (m00 > 0)
  double dolp = 0;     // degree of linear polarization hypot(m10, m20) / m00, in [0, 1]
  double aop_deg = 0;  // angle of polarization 0.5 atan2(m20, m10) in (-90, 90]: 0 along s
                       // (normal to the plane holding the normal and the exit), +-90 along p
};

// One outgoing direction of the slice. The in-plane angle runs from the normal, positive towards
// the mirror side (phi_i + 180), negative towards the light (phi_i); |angle| > 90 is transmitted.
struct SlicePoint {
  double angle_deg = 0;
  double theta_deg = 0, phi_deg = 0;  // the outgoing direction as `gonio eval --out` takes it
  std::vector<double> value;          // f per bin, 1/sr
  double luminance = 0;               // Y of f (CIE 1931 under D65, white = 1), 1/sr
  Rgb colour;                         // encoded sRGB of f's chromaticity, brightest component 1
  bool spike = false;                 // part of PlotData's spike: not drawn as a curve
  Polarization polar;                 // --polarization: the mirror direction's only
};

// Slice points within this angle of the mirror direction may form a spike (PlotData::spike).
inline constexpr double kSpikeHalfWidthDeg = 2.0;
// ... when their luminance exceeds this many times the largest elsewhere on the slice.
inline constexpr double kSpikeRatio = 10.0;

// One cell of the hemisphere map: grid column i (left to right), row j (top to bottom).
struct MapCell {
  int i = 0, j = 0;
  double theta_deg = 0, phi_deg = 0;
  std::vector<double> value;  // f per bin, 1/sr
  double luminance = 0;       // Y of f, 1/sr
  Rgb colour;                 // encoded sRGB of f times the map's display scale, clipped
  Polarization polar;         // --polarization
};

struct PlotData {
  std::string material, description;
  std::string plan;  // one line: sampled directions, rays, bins
  double theta_deg = 0, phi_deg = 0;
  bool interpolated = false;          // the incident direction lies between sampled ones
  std::vector<double> wavelength_nm;  // bin centres
  double min_nm = 380, max_nm = 780;

  // (a)
  std::vector<int> curve_bins;  // bins drawn as curves
  bool log_scale = false;
  bool has_transmission = false;  // the slice goes below the surface too
  std::vector<SlicePoint> slice;  // in order of angle; the mirror direction is always one
  // The mirror direction (theta_i, phi_i + 180). mirror_peak: its luminance exceeds every map
  // cell's by half as much again -- a specular peak narrower than a map cell, which the map
  // then marks with its colour.
  SlicePoint mirror;
  bool mirror_peak = false;
  // A spike: slice points within max(kSpikeHalfWidthDeg, 2 steps) of the mirror direction whose
  // luminance exceeds kSpikeRatio times the largest luminance elsewhere on the reflected slice
  // (e.g. a flat top's mirror delta cell, 10^4 /sr over a platelet lobe of 1 /sr). They are left
  // out of the curves and of the radius's scale and drawn as a marker at the rim with their
  // value, so the lobe keeps its size. None when nothing else on the slice is lit.
  bool spike = false;
  double spike_angle_deg = 0;  // the brightest spike point's angle
  double spike_luminance = 0;  // its Y, 1/sr
  double spike_max_value = 0;  // the largest value of any drawn bin among the spike points, 1/sr
  // The log radius's floor (the value at the centre, 1/sr): request.log_floor when given, else a
  // power of ten at or below the 5th percentile of the positive values the slice draws (spike
  // left out), at most 8 decades below the largest. 0 (hand-made data): 4 decades below.
  double log_floor = 0;

  // (b) sigma = sqrt(sum_k w_k^2 var_k): the interpolation's weights w_k (found with
  // storage::ComputeAlbedo itself) on each bracketing sample's variance, the sum of its
  // records' variances per bin and flag (independent Monte Carlo estimates).
  std::vector<double> reflectance, transmittance, reflectance_sigma, transmittance_sigma;
  bool has_variance = false;  // some record stores a variance
  Rgb albedo_colour;          // encoded sRGB of the reflectance under D65

  // (c)
  int map_grid = 0;
  double map_scale = 1;  // display colour = linear sRGB of (f * map_scale), so a flat f of
                         // 1 / map_scale per sr is white
  std::vector<MapCell> map;
  // The map's colour bar, in the map's own colours: linear sRGB of the mean chromaticity of the
  // map's cells (their summed XYZ), largest component 1. A cell of that chromaticity and
  // luminance Y is drawn as the bar at Y / bar_max_luminance. Grey (1, 1, 1) for a dark map.
  Rgb bar_colour{1, 1, 1};
  double bar_max_luminance = 0;  // Y (1/sr) at the bar's top: bar_colour's Y / map_scale
                                 // (0, hand-made data: 1 / map_scale)

  // (d), (e) --polarization: the map's cells' (and the mirror's) Polarization, drawn as two more
  // discs under the rest (DoLP in grey levels, AoP in hues; PolarizationColour).
  bool polarization = false;
};

// The discs' colours (encoded sRGB bytes' values in [0, 1]): DoLP as grey level dolp (black 0,
// white 1); AoP as the hue 2 aop_deg on the HSV circle at full saturation and value (red along
// s, cyan along p), grey 0.5 where DoLP < kAopMinDolp (no meaningful angle); cells with no light
// (below kPolarDark of the brightest) in both discs as kNoLight.
inline constexpr double kAopMinDolp = 0.02;
// Map cells with a luminance below this fraction of the brightest cell's count as no light.
inline constexpr double kPolarDark = 1e-3;
inline constexpr Rgb kNoLight{0.16, 0.24, 0.42};
Rgb DolpColour(const Polarization& p);
Rgb AopColour(const Polarization& p);

// Everything a plot shows, from a database's query object and its material and plan (for the
// title). Errors: OUT_OF_RANGE for an incident direction outside the sampled range (naming it),
// INVALID_ARGUMENT for a wavelength outside the bins, a step or grid out of bounds, a log floor
// that is not positive or not below the slice's largest drawn value, --polarization on a
// database without Mueller matrices (naming --polarimetric).
absl::StatusOr<PlotData> ComputePlotData(const storage::BrdfQuery& query,
                                         const proto::Material& material,
                                         const proto::SamplingPlan& plan,
                                         const PlotRequest& request);

// Where things are drawn, in pixels (the PNG's) or points (the SVG's), y downwards.
struct Rect {
  double x = 0, y = 0, w = 0, h = 0;
};
struct PolarAxes {
  double cx = 0, cy = 0, radius = 0;  // the centre is the surface point; radius is r_max's
  bool log_scale = false;
  double r_max = 1;  // value at the outer ring, 1/sr
  double r_min = 0;  // log scale: value at the centre (values at or below it are drawn there)
  bool full_circle = false;  // transmission below the surface line
};
struct PlotLayout {
  int width = 0, height = 0;
  double scale = 1;  // of the fonts and lines: 1 at 1200x800 (without the --polarization band)
  Rect title, slice_panel, albedo_panel, map_panel;
  Rect polar_panel;  // --polarization: the band under the rest holding (d) and (e)
  double dolp_cx = 0, aop_cx = 0, polar_cy = 0, polar_radius = 0;  // the two discs
  Rect dolp_bar, aop_bar;  // their scales (0 at the left, 1 or +90 degrees at the right)
  PolarAxes polar;
  double legend_y = 0;                            // baseline of the slice legend's first line
  double map_cx = 0, map_cy = 0, map_radius = 0;  // theta_o = 90 at map_radius
  bool map_bar_below = false;  // the map's scale bar under the disc (else right of it)
  Rect map_bar;                // the bar: 0 at its left (below) or bottom (right), top value at
                               // its right or top
};
PlotLayout ComputeLayout(const PlotData& data, int width, int height);

// Distance from the polar centre at which value f is drawn.
double PolarRadius(const PolarAxes& axes, double f);
// The picture position of slice angle `angle_deg` at value f.
void PolarPoint(const PolarAxes& axes, double angle_deg, double f, double* x, double* y);

enum class ImageFormat { kPng, kSvg };
// From the file name's extension (.png or .svg, any case); INVALID_ARGUMENT naming it otherwise.
absl::StatusOr<ImageFormat> FormatForPath(const std::string& path);

// Draws the plot at width x height (pixels for PNG, points for SVG) into `path`, the format
// chosen by its extension. INVALID_ARGUMENT for a size that is not positive or above 16384, or an
// unknown extension; INTERNAL when cairo cannot write the file (its message and the path).
absl::Status DrawPlot(const PlotData& data, int width, int height, const std::string& path);

}  // namespace gonio::client::plot

#endif  // GONIO_CLIENT_PLOT_PLOT_H_
