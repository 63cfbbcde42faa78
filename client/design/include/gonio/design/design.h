// Inverse design (issue 29 item 3): the values of a few material fields that make a material's
// BRDF closest to a target's.
#ifndef GONIO_DESIGN_DESIGN_H_
#define GONIO_DESIGN_DESIGN_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/instruments/measure.h"
#include "gonio/storage/query.h"

namespace gonio::design {

struct Variable {
  std::string field;  // a FIELD path (gonio/sweep/field_path.h)
  double lo = 0, hi = 0;
};

// "FIELD=LO:HI" with LO < HI, both finite. INVALID_ARGUMENT "--vary '...': ..." otherwise (an
// empty range is one).
absl::StatusOr<Variable> ParseVary(const std::string& spec);

// The distance between two databases of the same plan: the RMS over every sampled incident
// direction of `target` and every bin of the albedo difference (reflectance and transmittance),
// plus the RMS of pi (f_a - f_target) over the plane of incidence in 5 degree steps (the mirror's
// own +-2.5 degrees left out, where a specular cell's height says more about the cell than the
// material). FAILED_PRECONDITION when `a` lacks a direction of `target` or the bins differ.
absl::StatusOr<double> BrdfDistance(const storage::BrdfQuery& a, const storage::BrdfQuery& target);

// The distance of readings `a` from a target's (`gonio design --target`): the RMS over the
// target's aspecular angles of CIEDE2000(a, target) plus, for each of the target's gloss angles,
// |GU_a - GU_target| / 10. The weight makes a 10 GU step count as much as a colour difference of
// 1 (about a just perceptible one): gloss meters repeat to about 1 GU at high gloss and to a few
// at low, so a smaller weight would let gloss noise drive the search, and a larger one would let
// the gloss reading swamp the colour. For glossy targets (a film, a lightly rough coat) gloss
// then drives the roughness; for matte ones (paint-rough-3 reads 0.1, 1.4, 0.6 GU at 20, 60, 85)
// the term is small and the near-specular colour (aspecular -15, 15) carries the roughness.
// FAILED_PRECONDITION when `a` lacks a reading the target has.
inline constexpr double kGlossUnitsPerDeltaE = 10.0;
struct ReadingsResidual {
  double colour = 0;  // the RMS CIEDE2000 over the aspecular angles
  double gloss = 0;   // sum of |dGU| / kGlossUnitsPerDeltaE
  double total() const { return colour + gloss; }
};
absl::StatusOr<ReadingsResidual> ReadingsDistance(const instruments::Readings& a,
                                                  const instruments::Readings& target);

struct Evaluation {
  std::vector<double> x;
  double residual = 0;
  std::string stage;  // "grid" or "bobyqa"
};
struct DesignResult {
  std::vector<double> x;
  double residual = 0;
  int evaluations = 0;
  std::vector<Evaluation> path;  // every evaluation, in order
};

struct DesignOptions {
  int grid_points = 9;        // per variable in the global pass (the grid's product)
  int max_local = 40;         // BOBYQA evaluations after it
  double x_tolerance = 1e-3;  // relative to each variable's range
};

// Minimises `objective` over the box: a grid of `grid_points` per variable (the global first pass,
// since interference makes the objective multimodal), then NLopt's BOBYQA from the best grid
// point within a box of one grid step about it. An objective error stops the search and is
// returned. INVALID_ARGUMENT for no variables or a grid beyond 10000 points.
using Objective = std::function<absl::StatusOr<double>(const std::vector<double>&)>;
absl::StatusOr<DesignResult> Minimise(const std::vector<Variable>& variables,
                                      const Objective& objective, const DesignOptions& options);
// The same with an objective that takes many points at once (a coordinator runs them side by
// side): the whole grid pass is one call, each BOBYQA step a call of one point. It returns one
// value per point, in order; the search and its result are those of the one-point form.
using BatchObjective =
    std::function<absl::StatusOr<std::vector<double>>(const std::vector<std::vector<double>>&)>;
absl::StatusOr<DesignResult> Minimise(const std::vector<Variable>& variables,
                                      const BatchObjective& objective,
                                      const DesignOptions& options);

// The response-surface search (`gonio design --target --method surface`), for targets whose
// readings are smooth in the values but noisy run by run (a paint's: a new sphere diameter
// re-places every sphere, so common random numbers do not smooth it, and at a few thousand rays
// the point values of its multi-angle readings scatter by several CIELAB units).
//
// The readings as numbers, in the target's order: ln GU per gloss angle, ln HU of the haze
// (each floored at 0.01: a relative scale, as a meter's repeatability is), L*, a*, b* per
// aspecular angle, and L*, a*, b* of the hemispherical colour. FAILED_PRECONDITION when `a`
// lacks a reading the target has.
struct ReadingVector {
  std::vector<std::string> names;
  std::vector<double> values;
};
absl::StatusOr<ReadingVector> FlattenReadings(const instruments::Readings& a,
                                              const instruments::Readings& target);

// The quadratic in the variables scaled to [-1, 1] over the box (1, u_k, u_k u_l for k <= l)
// that fits `y` at the points `x` in least squares; INVALID_ARGUMENT when there are no more
// points than terms or the points do not determine it.
struct Quadratic {
  std::vector<Variable> box;
  std::vector<double> coefficients;
  double operator()(const std::vector<double>& x) const;
};
absl::StatusOr<Quadratic> FitQuadratic(const std::vector<Variable>& box,
                                       const std::vector<std::vector<double>>& x,
                                       const std::vector<double>& y);

struct SurfaceOptions {
  int grid_points = 5;         // per variable, cell centres as Minimise's grid (at least 3)
  bool noise_weighted = true;  // residuals over each reading's sigma (false: sigma 1 for all)
};
struct SurfaceReading {
  std::string name;
  double target = 0, fitted = 0, sigma = 0;
};
struct SurfaceResult {
  std::vector<double> x;
  double residual = 0;  // the fitted readings' chi-square at x per reading (about 1 at the truth)
  int evaluations = 0;  // runs: the grid and the two-seed noise pair
  std::vector<Evaluation> path;  // the runs' own chi-square per reading, "grid" and "noise"
  std::vector<SurfaceReading> readings;
};
// Readings (FlattenReadings' values) of the material at each point, the plan's seed advanced by
// `seed_offset`.
using ReadingsObjective = std::function<absl::StatusOr<std::vector<std::vector<double>>>(
    const std::vector<std::vector<double>>& xs, int seed_offset)>;
// Runs the grid in one call, fits every reading with FitQuadratic, and takes each reading's
// sigma as the larger of the fit's residual RMS (over the points less the terms: the run-to-run
// noise across variants plus what a quadratic misses) and the difference of two runs at the
// box's centre with two seeds over sqrt 2 (the noise the common random numbers hide from the
// fit: one seed's roughness shows the same rays at every point, a target's need not), at least
// 0.02. Then BOBYQA from every grid point on chi^2(x) = mean_i ((fit_i(x) - target_i) /
// sigma_i)^2 over the box; the lowest wins. Each reading counts by how well the runs determine
// it: the hemispherical colour and the gloss carry the values, the point colours barely.
absl::StatusOr<SurfaceResult> MinimiseSurface(const std::vector<Variable>& variables,
                                              const ReadingsObjective& readings,
                                              const ReadingVector& target,
                                              const SurfaceOptions& options);
// chi^2 per reading of `values` against the result's target and sigmas.
double ChiSquare(const SurfaceResult& r, const std::vector<double>& values);

}  // namespace gonio::design

#endif  // GONIO_DESIGN_DESIGN_H_
