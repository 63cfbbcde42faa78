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

namespace gonio::worker {

struct TraceOptions {
  int threads = 0;  // 0: all hardware threads
  // Called from the calling thread after each wave of chunks with the fraction of rays done
  // (the last call gets 1); returning false stops the task (CANCELLED).
  std::function<bool(double fraction_done)> progress;
};

// Traces plan.rays rays (plan as given by proto::WithDefaults) arriving from `incident` and
// returns the capture tree of task `task_index`. Ray r's random stream is a pure function of
// (plan.seed, task_index, r); rays are traced in fixed chunks whose results are combined in ray
// order, so any thread count gives byte-identical trees (trace_seconds, wall time, aside).
// Records come from storage::BuildCaptureRecords with the plan's subdivision settings (zero:
// storage::kDefaultSubdivision). `energy` accounts for the incident power per bin: coherent
// exits (reflected, transmitted), absorbed (layers, BLACK backing, Lambertian 1 - rho), cut_off
// (ray-tree children below plan.power_threshold or at plan.max_depth) and lost (DISCARD sides).
// A material, plan or incident direction the tracer cannot handle is INVALID_ARGUMENT naming
// the field; options.progress returning false gives CANCELLED; never aborts the process.
// Thread-safe: concurrent calls share nothing.
absl::StatusOr<proto::CaptureTree> TraceTask(const proto::Material& material,
                                             const proto::SamplingPlan& plan,
                                             uint32_t task_index,
                                             const proto::Direction& incident,
                                             const TraceOptions& options = {});

}  // namespace gonio::worker

#endif  // GONIO_WORKER_TRACER_H_
