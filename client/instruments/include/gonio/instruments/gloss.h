// Specular gloss (ISO 2813:2014 / ASTM D523-14): the luminous flux a receptor aperture collects
// about the mirror direction from a source aperture, relative to what polished black glass of
// index 1.567 sends there, times 100 gloss units (GU).
#ifndef GONIO_INSTRUMENTS_GLOSS_H_
#define GONIO_INSTRUMENTS_GLOSS_H_

#include <vector>

#include "absl/status/statusor.h"
#include "gonio/storage/query.h"

namespace gonio::instruments {

// The primary standard of the gloss scale: polished black glass, n = 1.567 at 587.6 nm.
inline constexpr double kBlackGlassIndex = 1.567;

// One gloss geometry: incidence angle and the angular sizes (full widths, degrees) of the source
// image and of the receptor aperture, in the plane of measurement and perpendicular to it.
struct GlossGeometry {
  double theta_deg;
  double source_in_plane_deg, source_perpendicular_deg;
  double receptor_in_plane_deg, receptor_perpendicular_deg;
};

// The three geometries of ISO 2813 Table 1 (and ASTM D523 Table 1): source image 0.75 x 2.5
// degrees; receptor 1.80 x 3.6 at 20, 4.4 x 11.7 at 60, 4.0 x 6.0 at 85 degrees.
const std::vector<GlossGeometry>& StandardGlossGeometries();

// The fraction of the source's directions whose reflection by a mirror, displaced by
// (alpha, beta) degrees from the nominal mirror direction (alpha in the plane of measurement,
// beta across it), lands in the receptor: the source aperture convolved with the receptor
// aperture, a product of two trapezoids (1 about the mirror when the receptor is wider than the
// source). A database samples incident directions on a grid, so the source's spread of incidence
// is taken as a shift of the reflected pattern -- exact for a mirror, first order for a lobe.
double ApertureWeight(const GlossGeometry& g, double alpha_deg, double beta_deg);

// The spectral reflectance (per bin) that the receptor of `g` collects from `q` with light
// incident at (g.theta_deg, phi 0): the integral of f cos(theta_o) ApertureWeight over outgoing
// directions, by importance sampling the query (q.Sample, drawn in proportion to the records'
// flux, so a mirror's narrow cell is found however small) with `samples` points of a fixed
// Halton sequence: deterministic, and exact for a single specular cell inside the flat top.
// FAILED_PRECONDITION when the database has no sampled incident direction (g.theta_deg, 0).
absl::StatusOr<std::vector<double>> ApertureReflectance(const storage::BrdfQuery& q,
                                                        const GlossGeometry& g, int samples);

// What the same receptor collects from a smooth clear half-space of index n in air (a mirror of
// natural-light Fresnel reflectance, worker::FresnelCoefficients, weighted by ApertureWeight at
// the mirror direction).
double MirrorApertureReflectance(double index, const GlossGeometry& g);

// Gloss in GU: 100 times the luminous (CIE Y under D65 over the database's bins) ratio of
// ApertureReflectance to MirrorApertureReflectance(kBlackGlassIndex). (ISO 2813 weights with
// illuminant C; only D65 is tabulated here, and for a spectrally flat standard the ratio moves
// little with the illuminant.)
absl::StatusOr<double> Gloss(const storage::BrdfQuery& q, const GlossGeometry& g, int samples,
                             double standard_index = kBlackGlassIndex);

// Reflection haze by ASTM E430 Method B: light incident at 20 degrees, the flux collected by
// two narrow windows centred 1.9 degrees either side of the mirror direction in the plane of
// measurement (reflection angles 18.1 and 21.9 degrees), relative to the flux the standard's
// black glass sends into the same window centred on the mirror, times 100 (haze units): 0 for a
// mirror, large where a glossy finish scatters a halo about its highlight. The windows' sizes are
// not in the sources at hand; we take E430's 0.44 degree slit in the plane and the 20 degree
// gloss receptor's 3.6 degrees across it, with the 20 degree gloss source (0.75 x 2.5 degrees).
struct HazeGeometry {
  double theta_deg;
  double offset_deg;  // of each window's centre from the mirror direction, in the plane
  double source_in_plane_deg, source_perpendicular_deg;
  double window_in_plane_deg, window_perpendicular_deg;
};
const HazeGeometry& E430HazeGeometry();

// The spectral reflectance (per bin) one window collects about in-plane offset `offset_deg` from
// the mirror (positive away from the source): the integral of f cos(theta_o) ApertureWeight over
// the window, by the midpoint rule on a fixed grid of `n` x `n` directions over the window's
// support convolved with the source. Unlike ApertureReflectance this needs no lobe to find: a
// window off the mirror sees the smooth flank of a lobe (and nothing of a mirror), so a grid of
// the query's values integrates it with no sampling noise.
absl::StatusOr<std::vector<double>> WindowReflectance(const storage::BrdfQuery& q,
                                                      const HazeGeometry& g, double offset_deg,
                                                      int n = 64);

// E430 Method B's haze in haze units: 100 times the luminous mean of the two windows' reflectance
// over what black glass of `standard_index` sends into one window centred on the mirror.
// FAILED_PRECONDITION when the database has no sampled incident direction (g.theta_deg, 0).
absl::StatusOr<double> Haze(const storage::BrdfQuery& q, const HazeGeometry& g = E430HazeGeometry(),
                            double standard_index = kBlackGlassIndex);

}  // namespace gonio::instruments

#endif  // GONIO_INSTRUMENTS_GLOSS_H_
