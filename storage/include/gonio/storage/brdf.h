// Merging per-angle trees into one sphere, and what can be read off it: albedo and BRDF (eq. 9).
#ifndef GONIO_STORAGE_BRDF_H_
#define GONIO_STORAGE_BRDF_H_

#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::storage {

// Unions the per-angle trees of a job into one sphere (3.2). `trees` may come in any order and
// must hold exactly one tree per incident direction of `plan` (matched by task_index); the
// result is in plan order, so the same job gives the same sphere whatever order results came in.
absl::StatusOr<proto::BrdfSphere> MergeCaptureTrees(const proto::SamplingPlan& plan,
                                                    std::vector<proto::CaptureTree> trees);

// Index of the sampled incident direction equal to (theta, phi) within 1e-6 degrees (phi is
// ignored at theta = 0); NOT_FOUND listing the sampled directions otherwise.
absl::StatusOr<int> FindIncident(const proto::BrdfSphere& sphere, double theta_deg, double phi_deg);

// Directional-hemispherical reflectance and transmittance spectra: the sums of the records'
// ratios of that incident direction.
struct Albedo {
  std::vector<double> wavelength_nm, reflectance, transmittance;
};
absl::StatusOr<Albedo> ComputeAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                     double phi_deg);

// BRDF (theta_out < 90) or BTDF (theta_out > 90) in 1/sr, eq. 9: ratio / (dw_k |cos theta_k|)
// of the record whose cell holds the outgoing direction; zero where no record is. dw_k cos
// theta_k is the cell's exact projected solid angle (CellProjectedSolidAngle), so the value is
// the cell-average BRDF. `in` must be a sampled direction (FindIncident); INVALID_ARGUMENT for
// out.theta_deg outside [0, 180].
absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in,
                                                 const proto::Direction& out);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_BRDF_H_
