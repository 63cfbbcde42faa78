// `--theta auto` (issue 31 item 3): incident angles chosen where the BRDF needs them. The client
// traces a coarse set of thetas, then in passes the midpoint of each interval and measures its
// interpolation error (storage/interpolation_error.h: the query's BRDF interpolated from the
// thetas traced before it, against its own trace). Linear interpolation's error goes as the
// square of the interval, so a midpoint whose error e exceeds the target E makes its halves'
// errors about e / 4: at most 4 E, the midpoint's own sample is enough ("added"); above it, both
// halves' midpoints are traced in the next pass ("refine"), until an interval would be narrower
// than min_spacing_deg or max_angles are used up ("limit"). Every traced theta stays in the
// database as a sample; SamplingPlan.theta_choices says why each is there.
#ifndef GONIO_CLIENT_THETA_AUTO_H_
#define GONIO_CLIENT_THETA_AUTO_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/database.h"

namespace gonio::client {

inline constexpr double kThetaAutoStart[] = {0.0, 30.0, 60.0, 85.0};
inline constexpr uint32_t kThetaAutoMaxAngles = 24;
inline constexpr double kThetaAutoMinSpacingDeg = 2.0;
// Halving an interval divides linear interpolation's error by about this.
inline constexpr double kThetaAutoHalving = 4.0;

// `auto` with its defaults made explicit, so a database says what it ran with.
proto::ThetaAuto DefaultThetaAuto();
// Checks a plan's theta_auto (INVALID_ARGUMENT naming the field: "plan.theta_auto.max_angles:
// ..."): a target error above 0, one azimuth, at least two start angles, sorted, in [0, 90),
// max_angles from their count to 90, min_spacing_deg in [0.1, 45].
absl::Status ValidateThetaAuto(const proto::SamplingPlan& plan);

// Traces one pass: an ordinary plan whose theta_deg are the pass's angles (theta_auto cleared)
// into its database. `pass` counts from 0.
using TracePass =
    std::function<absl::StatusOr<storage::BrdfDatabase>(const proto::SamplingPlan& plan, int pass)>;
// Called after each pass with a line saying what it traced and decided (may be empty).
using PassReport = std::function<void(const std::string& line)>;

// Runs the passes for `plan` (theta_auto set; ValidateThetaAuto first) and returns the merged
// database: every traced sample in theta order, the plan with theta_deg the thetas chosen and
// theta_choices filled. Pass k > 0 runs with the seed TaskSeed(seed, 2^31 + k), so no two passes
// share a random stream; the same plan gives the same database.
absl::StatusOr<storage::BrdfDatabase> RunThetaAuto(const proto::SamplingPlan& plan,
                                                   const TracePass& trace,
                                                   const PassReport& report);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_THETA_AUTO_H_
