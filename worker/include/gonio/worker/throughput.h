// Throughput of the tracer against raw Embree on the same scene (issue 4's benchmark): what the
// optics, the double refinement and the ray tree cost per ray segment.
#ifndef GONIO_WORKER_THROUGHPUT_H_
#define GONIO_WORKER_THROUGHPUT_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::worker {

struct ThroughputReport {
  uint64_t rays = 0;      // incident rays traced per pass
  uint64_t segments = 0;  // the tracer's BVH-query segments per pass, all replayed through Embree
  uint64_t raw_hits = 0;  // how many of them plain Embree found a hit for
  // Best of the repeats, one thread, in CPU seconds of that thread (CLOCK_THREAD_CPUTIME_ID):
  // "per core" -- on a shared machine wall time also counts the waits for a core, which made
  // the same-run ratio swing from 0.6 to 0.9 between runs of one binary. Wall seconds beside.
  double tracer_seconds = 0.0;  // tracing only
  double embree_seconds = 0.0;  // rtcIntersect1 only
  double tracer_wall_seconds = 0.0, embree_wall_seconds = 0.0;

  double tracer_rate() const { return segments / tracer_seconds; }  // segments/s per core
  double embree_rate() const { return segments / embree_seconds; }
  double ratio() const { return tracer_rate() / embree_rate(); }
};

// Builds the geometry of `material` once, traces plan.rays rays of task 0 at `incident` on one
// thread while recording every segment's origin and direction, then `repeats` times alternately
// traces them again (timed, not recording) and casts the recorded segments through plain
// rtcIntersect1 on the same Embree scene (timed): the same number of rays with the same
// direction distribution. Geometry building and capture-tree building are not timed. Errors as
// TraceTask's.
absl::StatusOr<ThroughputReport> MeasureThroughput(const proto::Material& material,
                                                   const proto::SamplingPlan& plan,
                                                   const proto::Direction& incident,
                                                   int repeats = 3);

}  // namespace gonio::worker

#endif  // GONIO_WORKER_THROUGHPUT_H_
