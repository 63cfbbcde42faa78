// `gonio fit`: a least-squares fit of the analytic BRDF of microfacet.h (a rough dielectric
// specular lobe, Walter et al. 2007, plus a Lambertian term per wavelength bin) to a BRDF
// database, so that a simulated material can be handed to any renderer as a few numbers.
//
// What is fitted. At every sampled incident direction the database's reflected light is read as
// storage::IncidentBrdf's cells (the records' cells in the surface frame, each with the mean of
// BrdfQuery's BRDF over it, as `gonio eval` evaluates it). The model is compared with each cell
// as eq. 9 of the paper defines the captured value: the BRDF averaged over the cell with weight
// |cos theta_o| dw (a quadrature of the specular lobe over the cell, fine enough for the
// narrowest lobe the fit allows). A cell's residual per bin is the difference of the two fluxes
// (value x projected solid angle, so cos theta_o is in the weight) divided by an estimate of
// the flux's Monte Carlo standard error: the captured exits are counted as if each carried the
// bin's mean exit power (reflectance / rays), a Poisson count, floored at `min_exits` exits;
// first counted from the captured flux, then (reweight_passes times) from the fitted model's,
// which removes the low bias of data-based weights. A bright specular peak is thus weighed by its
// own (relative) noise and does not swamp the diffuse cells; a cell with one stray exit does not
// pull the fit either.
//
// The solver is Ceres (Levenberg-Marquardt, bounds on every parameter), started from a few
// roughnesses; the best solution is kept.
#ifndef GONIO_FIT_FIT_H_
#define GONIO_FIT_FIT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/fit/microfacet.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"

namespace gonio::fit {

// The fit's bounds. The specular quadrature resolves lobes down to alpha_min.
inline constexpr double kMinAlpha = 0.02, kMaxAlpha = 1.5;
inline constexpr double kMinEta = 1.01, kMaxEta = 4.0;

// One captured cell at one incident direction, ready for the fit.
struct FitCell {
  storage::SphericalPolygon polygon;  // surface frame, upper hemisphere
  double projected = 0;               // projected solid angle (the integral of cos theta_o)
  std::vector<double> value;          // captured cell-mean BRDF per bin, 1/sr
  // The quadrature of the |cos theta_o|-weighted cell mean: directions and weights (sum 1).
  std::vector<Vec3> points;
  std::vector<double> weights;
};

struct FitIncident {
  proto::Direction direction;  // as sampled, degrees
  Vec3 in;                     // unit, surface frame
  uint64_t rays = 0;
  std::vector<double> reflectance;  // the database's albedo per bin (BrdfQuery::AlbedoAt)
  std::vector<FitCell> cells;
};

// The data of a fit: every sampled incident direction's reflected cells.
struct FitData {
  std::string material;
  std::vector<double> wavelength_nm;
  double ambient_index = 1;  // of the medium above: the fitted index is eta times this
  std::vector<FitIncident> incident;
};

struct FitOptions {
  Distribution distribution = Distribution::kBeckmann;
  // Floor of the exit count in a cell's standard error (see above).
  double min_exits = 10;
  // Refits with the weights of the fitted model's fluxes instead of the captured ones (fit.cpp).
  int reweight_passes = 2;
  // Incident directions above this theta are left out (grazing light on a finite tile).
  double max_theta_deg = 85;
  // Angular size of the specular quadrature's sub-triangles, degrees.
  double quadrature_deg = 0.75;
  int threads = 2;
};

// A cell of `polygon` (surface frame, upper hemisphere, n >= 3) holding the captured cell means
// `value`, with its quadrature for incident direction `in`: the polygon's fan triangles
// subdivided until they are no larger than options.quadrature_deg near the mirror direction of
// `in` and a quarter of their distance from it further out (at most 8 degrees). Empty (no
// points) when the polygon has no area above the horizon.
FitCell MakeFitCell(const storage::SphericalPolygon& polygon, std::vector<double> value,
                    const Vec3& in, const FitOptions& options);

// Reads the reflected cells of every sampled incident direction of `query` with theta up to
// options.max_theta_deg. FAILED_PRECONDITION when nothing is left to fit: no incident direction
// in range, or no reflected light at any (a transmission-only database, which the message says).
absl::StatusOr<FitData> CollectFitData(const storage::BrdfQuery& query, const FitOptions& options);

// The albedo of the fitted model against the database's, at one sampled incident direction.
struct AlbedoComparison {
  double theta_deg = 0, phi_deg = 0;
  std::vector<double> database, fit;  // per bin
};

struct FitResult {
  Distribution distribution = Distribution::kBeckmann;
  double alpha = 0;
  double eta = 0;    // relative index of the interface
  double index = 0;  // eta times the ambient index: the index of the medium below
  std::vector<double> wavelength_nm;
  std::vector<double> diffuse;  // Lambertian albedo rho per bin (f = rho / pi)
  // sqrt(sum P (f_fit - f_db)^2 / sum P f_db^2) over every cell (projected solid angle P),
  // bin and incident direction: the relative RMS error of the fit.
  double rms_error = 0;
  // sqrt(sum P (f_fit - f_db)^2 / sum P): the same in 1/sr.
  double rms_error_per_sr = 0;
  // The weighted sum of squared residuals per degree of freedom (about 1 when the misfit is
  // the Monte Carlo noise the weights assume).
  double chi2_per_dof = 0;
  int cells = 0;  // (incident, cell) pairs fitted
  int residuals = 0;
  int iterations = 0;  // of the kept solution's solve
  bool converged = false;
  bool alpha_at_bound = false, eta_at_bound = false;
  std::vector<AlbedoComparison> albedo;
};

// Fits data; INVALID_ARGUMENT for data with no cells.
absl::StatusOr<FitResult> FitBrdf(const FitData& data, const FitOptions& options);

// The fitted model's value per bin at (in, out), 1/sr (zero unless both are above the surface).
std::vector<double> EvaluateFit(const FitResult& fit, const Vec3& in, const Vec3& out);

// The fitted model's directional-hemispherical reflectance per bin at `in`.
std::vector<double> FitAlbedo(const FitResult& fit, const Vec3& in);

}  // namespace gonio::fit

#endif  // GONIO_FIT_FIT_H_
