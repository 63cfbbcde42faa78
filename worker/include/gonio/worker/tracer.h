// Tracing one task: N rays at one incident direction into a material, captured in a per-angle
// capture tree (paper sections 2 and 3.2).
#ifndef GONIO_WORKER_TRACER_H_
#define GONIO_WORKER_TRACER_H_

#include <cstdint>
#include <functional>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"
#include "gonio/service.pb.h"

namespace gonio::worker {

struct TraceOptions {
  int threads = 0;  // 0: all hardware threads
  // Called from the calling thread after each wave of chunks with the fraction of rays done
  // (the last call gets 1); returning false stops the task (CANCELLED).
  std::function<bool(double fraction_done)> progress;
  // A flat periodic stack (thin films, glass) is translation invariant: one ray tree serves every
  // ray of the task (the same result up to rounding, ~1e-14). False traces every ray, as the
  // tracer did before (for the benchmark and the test that compare the two).
  bool reuse_flat_trees = true;
};

// Traces plan.rays rays (plan as given by proto::WithDefaults) arriving from `incident` and
// returns the capture tree of task `task_index`. Ray r's random stream is a pure function of
// (plan.seed, task_index, r); rays are traced in fixed chunks whose results are combined in ray
// order, so any thread count gives byte-identical trees (trace_seconds, wall time, aside).
// Records come from storage::BuildCaptureRecords with the plan's subdivision settings (zero:
// storage::kDefaultSubdivision).
//
// The ray tree (section 2): at flat layer boundaries met by a ray whose history is all flat
// (a "planar tree": thin films, glass), both children are traced down to
// min(plan.power_threshold, 1e-15) and up to 16 x plan.max_depth, and coinciding waves merge, so
// interference comes out complete. Everywhere else (rough facets, spheres, platelets, anything
// after them) both children are traced while both carry plan.power_threshold and the incident
// ray has splits left (plan.scatter_splits at Fresnel events and plan.platelet_splits at
// platelets, none by default; with plan.surface_splits, the default, at every event met from
// the ambient whatever the budget; and, plan.spectral_splits times per ray (once by default in
// the default tree), where the transmitted child would enter an absorbing sphere or layer that
// takes much more of some of the ray's bins than of others); otherwise Russian roulette picks
// one child with probability proportional to its power and scales it to carry its parent's
// power (for platelet beams, whose spectra differ, bin by bin with one random number), so no
// power is created or lost by it; the survivor starts a new coherence group (a rouletted
// amplitude never enters a cross term). Such scattered rays are not cut for depth while bright:
// below 1e-4 of the incident power they play Russian roulette for termination, and only
// 64 x plan.max_depth bounds them. A flat periodic stack is translation invariant: its tree is
// traced once and reused for every ray (TraceOptions::reuse_flat_trees). The geometry of the
// last material traced is kept for the next task of the same material (it does not depend on
// the incident direction), so a job's tasks build it once per process.
// Any other sample is turned by a random azimuth per incident ray, its exits turned back, when
// the plan asks for orientation averaging (SamplingPlan.azimuth_average; by default, whatever
// the azimuth list): the BRDF averaged over the sample's orientations.
//
// `energy` accounts for the incident power per bin, exactly ray by ray: coherent exits
// (reflected, transmitted); absorbed (Bouguer in layers and spheres, BLACK backing, Lambertian
// 1 - rho; for planar trees summed coherently like the exits, since parallel waves absorb
// coherently); cut_off (branches at the depth bound or below the planar cut, what a
// platelet's truncated thin-film tree did not return -- its cut branches and the interference
// they would have added, which can be slightly negative -- and the termination roulette's
// deviation from its expectation, zero in the mean); lost (DISCARD sides, untraceable rays).
// A material, plan or incident direction the tracer cannot handle is INVALID_ARGUMENT naming
// the field (also when spheres or platelets cannot be placed, or rough interfaces would cross);
// options.progress returning false gives CANCELLED; never aborts the process.
// Thread-safe: concurrent calls share nothing.
absl::StatusOr<proto::CaptureTree> TraceTask(const proto::Material& material,
                                             const proto::SamplingPlan& plan, uint32_t task_index,
                                             const proto::Direction& incident,
                                             const TraceOptions& options = {});

// One piece of a round of a target-error plan (issue 31 item 2; storage::RoundsAsTasks): rays
// [first_ray, end_ray) of task `task_index`, whole chunks, each ray as TraceTask traces it, and
// their exits packed (storage::PackExits) with each chunk's energy sums, for the coordinator to
// join to the direction's other pieces (storage::MergeRoundPieces). A range that is not whole
// chunks within the plan's rounds, or a plan without a target error (or polarimetric), is
// INVALID_ARGUMENT; otherwise as TraceTask.
absl::StatusOr<proto::RoundPiece> TracePiece(const proto::Material& material,
                                             const proto::SamplingPlan& plan, uint32_t task_index,
                                             const proto::Direction& incident, uint64_t first_ray,
                                             uint64_t end_ray, const TraceOptions& options = {});

}  // namespace gonio::worker

#endif  // GONIO_WORKER_TRACER_H_
