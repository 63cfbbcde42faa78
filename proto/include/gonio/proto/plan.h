// Sampling plans: defaults, validation, incident directions, wavelength bins, task seeds.
#ifndef GONIO_PROTO_PLAN_H_
#define GONIO_PROTO_PLAN_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::proto {

inline constexpr uint64_t kDefaultRays = 10000;
inline constexpr uint32_t kDefaultWavelengths = 20;
inline constexpr double kDefaultMinNm = 380.0;
inline constexpr double kDefaultMaxNm = 780.0;
inline constexpr uint64_t kDefaultSeed = 19940724;  // SIGGRAPH '94; any fixed value would do
inline constexpr double kDefaultPowerThreshold = 1e-9;
inline constexpr uint32_t kDefaultMaxDepth = 64;

// Limits that protect the coordinator.
inline constexpr uint64_t kMaxRays = 100'000'000;
// A job of 10^6 tasks is possible (issue 27); a coordinator accepts kDefaultMaxDirections unless
// its --max-directions says otherwise.
inline constexpr int kMaxDirections = 1'000'000;
inline constexpr int kDefaultMaxDirections = 100'000;
inline constexpr uint32_t kMaxWavelengths = 400;
inline constexpr uint32_t kMaxLevelCap = 20;
inline constexpr uint32_t kMaxScatterSplits = 64;
// SamplingPlan.target_error: rounds are whole chunks of the tracer's (worker/tracer.cpp
// kChunkRays), so a task that stops after N rays traced exactly what a plan of N rays traces.
inline constexpr uint64_t kTargetErrorRoundRays = 1024;
inline constexpr uint32_t kTargetErrorMaxDoublings = 6;
// plan.rays rounded up to whole rounds, times 2^doublings: the first round (doublings 0) and the
// limit (kTargetErrorMaxDoublings) of a target-error task; storage::NextRoundRays sizes the rest.
uint64_t TargetErrorRays(const SamplingPlan& plan, uint32_t doublings);

// Whether each ray meets the tile turned by its own random azimuth (SamplingPlan.azimuth_average):
// unset means yes, whatever the azimuth list, since every material gonio describes is
// statistically isotropic (issue 26 item 4). Before issue 26 unset meant yes only for a plan of
// one azimuth (LegacyAveragesOrientation, what databases written then were traced with).
bool AveragesOrientation(const SamplingPlan& plan);
bool LegacyAveragesOrientation(const SamplingPlan& plan);
// What a job of this material and plan is traced as (never UNRECORDED): FLAT for a flat stack
// (IsFlatLayerStack, never turned), else AVERAGED or FIXED by AveragesOrientation.
Orientation OrientationOf(const Material& material, const SamplingPlan& plan);

// Fills unset or zero fields with defaults (an explicit `rays: 0` stays 0 and fails validation).
SamplingPlan WithDefaults(const SamplingPlan& plan);

// Limits a coordinator may tighten (never loosen past the constants above).
struct PlanLimits {
  int64_t max_directions = kDefaultMaxDirections;  // incident directions (tasks) per job
  uint64_t max_rays = kMaxRays;                    // rays per incident direction
};

// Checks a plan after WithDefaults. INVALID_ARGUMENT naming the field, e.g.
// "plan.rays: must be at least 1, got 0". The direction count is checked in 64 bits before any
// per-direction work, so a small request cannot make the caller allocate for billions of tasks.
absl::Status ValidatePlan(const SamplingPlan& plan, const PlanLimits& limits = {});

// Incident directions of a plan, theta-major then phi: task i traces IncidentDirections(p)[i].
std::vector<Direction> IncidentDirections(const SamplingPlan& plan);
// Their number, and direction i alone (i < IncidentDirectionCount), without building the list:
// a check of one task's result must not cost the size of its job (issue 27).
uint64_t IncidentDirectionCount(const SamplingPlan& plan);
Direction IncidentDirection(const SamplingPlan& plan, uint64_t i);

// Spectral bins (DESIGN.md): N equal bins in wavelength spanning [min, max] nm, reported at their
// centres. A bin's value is the average over the bin taken uniformly in wavenumber 1/lambda.
struct WavelengthBin {
  double lo_nm, hi_nm, center_nm;
  // Wavenumber centre and width in 1/nm: sigma in [1/hi, 1/lo].
  double sigma_center() const { return 0.5 * (1.0 / lo_nm + 1.0 / hi_nm); }
  double sigma_width() const { return 1.0 / lo_nm - 1.0 / hi_nm; }
};
std::vector<WavelengthBin> WavelengthBins(const SamplingPlan& plan);

// The random stream of a task is a pure function of (job seed, task index); of a ray, of
// (task seed, ray index). SplitMix64 finalisers.
uint64_t TaskSeed(uint64_t job_seed, uint32_t task_index);
uint64_t RaySeed(uint64_t task_seed, uint64_t ray_index);

}  // namespace gonio::proto

#endif  // GONIO_PROTO_PLAN_H_
