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

}  // namespace gonio::design

#endif  // GONIO_DESIGN_DESIGN_H_
