// How far the BRDF a query interpolates between sampled incident angles is from a direct trace
// at the same incident angle (issue 31 item 3, `--theta auto`): the measure that decides where
// a new incident angle is needed. Both sides are what a renderer reads (BrdfQuery), so the
// error is the one a user of the database sees between its samples.
#ifndef GONIO_STORAGE_INTERPOLATION_ERROR_H_
#define GONIO_STORAGE_INTERPOLATION_ERROR_H_

#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/query.h"

namespace gonio::storage {

// One outgoing direction of the lobe where the two are compared: values are the mean over the
// bins of f |cos theta_o| (1/sr), averaged over a window 6 degrees wide about `out`
// (interpolation_error.cpp).
struct LobePoint {
  proto::Direction out;
  double interpolated = 0, traced = 0;
  double relative() const { return traced > 0 ? (interpolated - traced) / traced : 0.0; }
};

struct InterpolationError {
  // The largest over the bins holding at least kErrorBinShare of the brightest bin's albedo of
  // |A_interpolated - A_traced| / A_traced, A the directional-hemispherical albedo (reflected plus
  // transmitted: the hemisphere integrals of the BRDF and the BTDF).
  double albedo = 0;
  // The RMS over `points` of their relative differences: the traced lobe's peak (of f cos theta_o)
  // in the plane of incidence (reflection), the points 5 and 10 degrees of theta_o either side of
  // it in that plane and the peak turned 10 degrees in phi_o, of those holding at least kLobeShare
  // of the peak's value (a lobe's tail is all noise in relative terms).
  double lobe = 0;
  double worst() const { return albedo > lobe ? albedo : lobe; }
  std::vector<LobePoint> points;
};
inline constexpr double kLobeShare = 0.25;

// The error of `interpolated` (a query over samples that do not include `in`) against `traced`
// (a query whose samples include `in`, e.g. the direct trace there alone) at incident direction
// `in`. OUT_OF_RANGE when `in` is outside either's sampled range; FAILED_PRECONDITION when their
// bins differ or the trace has no reflected light in the plane of incidence.
absl::StatusOr<InterpolationError> MeasureInterpolationError(const BrdfQuery& interpolated,
                                                             const BrdfQuery& traced,
                                                             const proto::Direction& in);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_INTERPOLATION_ERROR_H_
