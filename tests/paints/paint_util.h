// Shared helpers of the paints tests: tracing a shipped preset with the real tracer
// (worker::TraceTask), and reading what the public storage API reads off the result.
#ifndef GONIO_TESTS_PAINTS_PAINT_UTIL_H_
#define GONIO_TESTS_PAINTS_PAINT_UTIL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/proto/plan.h"
#include "gonio/sampling.pb.h"

namespace gonio::paints {

// The presets of issue 4 (names as `gonio run NAME` takes them).
const std::vector<std::string>& Section4Presets();

// A shipped preset, parsed and validated (client::LoadPreset).
absl::StatusOr<proto::Material> Preset(const std::string& name);

// A one-direction plan through proto::WithDefaults; power_threshold 0 keeps the default.
proto::SamplingPlan OnePlan(double theta_deg, uint64_t rays, uint32_t wavelengths,
                            uint64_t seed = 0, double power_threshold = 0.0);

// Task `task_index` of `plan` (whose only direction is traced), with `threads` threads. Distinct
// task indices give independent random streams (proto::TaskSeed).
absl::StatusOr<proto::CaptureTree> Trace(const proto::Material& material,
                                         const proto::SamplingPlan& plan, int threads = 2,
                                         uint32_t task_index = 0);

// The sphere of a single traced direction (storage::MergeCaptureTrees), for storage's public
// readers: ComputeAlbedo, EvaluateBrdf.
absl::StatusOr<proto::BrdfSphere> SphereOf(const proto::Material& material,
                                           const proto::SamplingPlan& plan,
                                           const proto::CaptureTree& tree);

// Directional-hemispherical reflectance per bin at the plan's direction (storage::ComputeAlbedo).
absl::StatusOr<std::vector<double>> Reflectance(const proto::Material& material,
                                                const proto::SamplingPlan& plan,
                                                const proto::CaptureTree& tree);

// Per bin: reflected + transmitted + absorbed + cut_off + lost - 1 (zero when energy balances).
std::vector<double> EnergyResidual(const proto::EnergyBalance& e);

// Wall-clock seconds since `start` (std::chrono::steady_clock).
// Monte Carlo standard error of R per bin from the records' variances (independent cells).
std::vector<double> ReflectanceError(const proto::CaptureTree& t);

double SecondsSince(double start);
double Now();

}  // namespace gonio::paints

#endif  // GONIO_TESTS_PAINTS_PAINT_UTIL_H_
