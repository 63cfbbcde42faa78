// Merging per-angle trees into one sphere, and what can be read off it: albedo and BRDF (eq. 9).
#ifndef GONIO_STORAGE_BRDF_H_
#define GONIO_STORAGE_BRDF_H_

#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

// Unions the per-angle trees of a job into one sphere (3.2). `trees` may come in any order and
// must hold exactly one tree per incident direction of `plan` (matched by task_index); the
// result is in plan order with each tree's records in (transmitted, key) order, so the same job
// gives the same bytes whatever order results came in. The sphere is one tree over the cell keys:
// a node exists where some direction has a record, and as directions arrive a cell that is a leaf
// for one may be an interior node holding the coarser record of another (records of one
// direction and flag never nest; INVALID_ARGUMENT if they do). Each tree's records must agree on
// their frame, which moves to IncidentSample.frame. Without the material the sphere does not know
// Tt's indices (ambient_index = backing_index = 0); the database writer fills them.
absl::StatusOr<proto::BrdfSphere> MergeCaptureTrees(const proto::SamplingPlan& plan,
                                                    std::vector<proto::CaptureTree> trees);
absl::StatusOr<proto::BrdfSphere> MergeCaptureTrees(const proto::Material& material,
                                                    const proto::SamplingPlan& plan,
                                                    std::vector<proto::CaptureTree> trees);

// Checks one worker's result before the coordinator counts it (issue 13): that it is the tree of
// task `task_index` of `plan` (task index, incident direction, rays, the plan's bin centres), that
// its records would merge (valid keys, no cell twice or nested, one frame, one value per bin),
// and that it is plausible: finite ratios in [0, kMaxPlausibleRatio], finite variances in
// [0, kMaxPlausibleVariance], at least one ray per record, an energy ledger (reflected +
// transmitted + absorbed + cut_off + lost) summing to 1 within kLedgerTolerance in every bin, and
// the records' ratios summing to the ledger's reflected and transmitted parts within the same
// tolerance. INVALID_ARGUMENT naming the field, e.g. "records[3].ratio[0]: 1e+300 is outside
// [0, 1.5]".
inline constexpr double kMaxPlausibleRatio = 1.5;
inline constexpr double kLedgerTolerance = 1e-3;
// A ratio's Monte Carlo variance (of its mean over the record's rays) cannot exceed the square
// of the largest plausible ratio (issue 27: a forged variance of 1e308 was published).
inline constexpr double kMaxPlausibleVariance = kMaxPlausibleRatio * kMaxPlausibleRatio;
absl::Status CheckCaptureTree(const proto::SamplingPlan& plan, uint32_t task_index,
                              const proto::CaptureTree& tree);

// The same check with the material the task was traced for (issue 27; storage/plausibility.cpp),
// which the coordinator uses: also nothing transmitted, in records or in the ledger, through an
// opaque (BLACK or LAMBERTIAN) backing; no reflected record in a cell wholly below the surface,
// nor a transmitted one wholly above (Tr/Tt undone); and no more reflected power per bin than
// FlatStackReflectanceBound allows. INVALID_ARGUMENT naming the field.
absl::Status CheckCaptureTree(const proto::Material& material, const proto::SamplingPlan& plan,
                              uint32_t task_index, const proto::CaptureTree& tree);

// An upper bound on the reflectance (natural light, the mean of s and p) of `m` at incidence
// theta when it is a stack of flat layers without inclusions over a BLACK or TRANSPARENT
// backing: tanh(sum of atanh |r_i|)^2 per polarization over its interfaces' Fresnel
// coefficients, which no phase between them (coherent or not) and no absorption can exceed.
// 1 for any other material, or where light meets an interface past its critical angle.
double FlatStackReflectanceBound(const proto::Material& m, double theta_deg);

// Index of the sampled incident direction equal to (theta, phi) within 1e-6 degrees (phi is
// ignored at theta = 0); NOT_FOUND listing the sampled directions otherwise.
absl::StatusOr<int> FindIncident(const proto::BrdfSphere& sphere, double theta_deg, double phi_deg);

// Interpolation over incident direction (3.4). A query (theta, phi) anywhere inside the sampled
// range is bracketed by the sampled thetas and phis (one phi sampled: the sphere is isotropic
// and any phi is accepted), weighted bilinearly; at a sampled direction the weight is 1 and the
// result is that direction's, exactly. Outside the range: OUT_OF_RANGE naming it. A sphere
// whose directions are not a theta x phi grid is FAILED_PRECONDITION, as is evaluating one with
// specular-frame transmitted records whose Tt indices are unknown (merged without the material).

// Directional-hemispherical reflectance and transmittance spectra.
struct Albedo {
  std::vector<double> wavelength_nm, reflectance, transmittance;
};
// Per sampled direction the sums of its records' ratios, mixed with the bilinear interpolation
// weights (so it is linear in the samples' sums: plots read the weights off it).
absl::StatusOr<Albedo> ComputeAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                     double phi_deg);
// What `gonio albedo` prints: BrdfQuery::AlbedoAt, the integral of the interpolated BRDF that
// eval returns (issue 26: the two agree between samples; at a sampled direction it is the
// sample's sums); ComputeAlbedo where no query can be built (a sphere whose Tt indices are
// unknown).
absl::StatusOr<Albedo> InterpolatedAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                          double phi_deg);

// BRDF (out.z >= 0) or BTDF (out.z < 0) in 1/sr, eq. 9. The outgoing direction is transformed
// by Tr (or Tt) of the query's own incident direction; each bracketing sample contributes its
// record there, ratio / (dw_k |cos theta_k|), with dw_k |cos theta_k| the exact projected solid
// angle of that record's cell taken back to the surface frame by the query's inverse transform
// and clipped to the outgoing hemisphere (so the value is the cell-average BRDF, a Lambertian
// reflector giving rho / pi in a cell of any size); the results are weighted bilinearly. Zero
// where no record is. Equivalent to subdividing the bracketing samples' cells to a common group
// (the finest of the four) and interpolating their ratios (IncidentBrdf). INVALID_ARGUMENT for
// out.theta_deg outside [0, 180].
absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in,
                                                 const proto::Direction& out);
absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in, const Vec3& out);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_BRDF_H_
