// Shared by the writers: colour weights of the database's bins, its sampled incident angles,
// the hemisphere sums of a spectrum, and a parallel loop.
#ifndef GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_
#define GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "colour.h"
#include "gonio/capture.pb.h"

namespace gonio::exports::internal {

// Per-bin weights giving CIE 1931 XYZ (white Y = 1) of a spectrum in the sphere's bins (equal
// bins over [min_nm, max_nm], DESIGN.md), through client::XyzWeightsD65. A spectrum of the same
// value v in every bin gives XYZ = v (D65 white), so a BRDF's Y is in 1/sr.
absl::StatusOr<std::vector<client::Xyz>> XyzWeights(const proto::BrdfSphere& sphere);
client::Xyz ToXyz(const std::vector<client::Xyz>& w, const double* spectrum);

// The distinct sampled incident thetas (sorted) and phis (as stored), in degrees.
std::vector<double> SampledThetas(const proto::BrdfSphere& sphere);
std::vector<double> SampledPhis(const proto::BrdfSphere& sphere);

// fn(i) for i in [0, n), spread over TBB's threads (fn must be thread-safe).
void ParallelFor(int n, const std::function<void(int)>& fn);

// Writes `bytes` to `path` (replacing it): INTERNAL naming the path on failure.
absl::Status WriteFileBytes(const std::string& path, const std::string& bytes);

}  // namespace gonio::exports::internal

#endif  // GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_
