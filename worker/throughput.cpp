#include "gonio/worker/throughput.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <memory>
#include <vector>

#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/coherence.h"
#include "ray_tree.h"

namespace gonio::worker {

absl::StatusOr<ThroughputReport> MeasureThroughput(const proto::Material& material,
                                                   const proto::SamplingPlan& plan_in,
                                                   const proto::Direction& incident, int repeats) {
  if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) return s;
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  if (absl::Status s = proto::ValidatePlan(plan); !s.ok()) return s;
  if (absl::Status s = proto::ValidateMaterialOver(material, plan.min_nm(), plan.max_nm());
      !s.ok()) {
    return s;
  }

  absl::StatusOr<std::unique_ptr<SampleGeometry>> geometry = SampleGeometry::Build(material);
  if (!geometry.ok()) return geometry.status();
  const Task task = MakeTask(geometry->get(), material, plan, 0, incident);

  ThroughputReport report;
  report.rays = plan.rays();
  std::vector<float> segments;
  {
    ChunkResult out;
    out.Reset(task.bins);
    RayTreeTracer tracer(task, &out, &segments);
    for (uint64_t r = 0; r < report.rays; ++r) tracer.TraceIncident(r);
  }
  report.segments = segments.size() / 6;
  using Clock = std::chrono::steady_clock;
  const auto cpu = [] {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  const auto wall = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  report.tracer_seconds = report.embree_seconds = std::numeric_limits<double>::infinity();
  report.tracer_wall_seconds = report.embree_wall_seconds = report.tracer_seconds;
  for (int k = 0; k < std::max(1, repeats); ++k) {
    ChunkResult out;
    out.Reset(task.bins);
    RayTreeTracer tracer(task, &out);
    const auto t0 = Clock::now();
    const double c0 = cpu();
    for (uint64_t r = 0; r < report.rays; ++r) tracer.TraceIncident(r);
    const double c1 = cpu();
    const auto t1 = Clock::now();
    report.raw_hits = (*geometry)->CastRaw(segments);
    const double c2 = cpu();
    const auto t2 = Clock::now();
    report.tracer_seconds = std::min(report.tracer_seconds, c1 - c0);
    report.embree_seconds = std::min(report.embree_seconds, c2 - c1);
    report.tracer_wall_seconds = std::min(report.tracer_wall_seconds, wall(t0, t1));
    report.embree_wall_seconds = std::min(report.embree_wall_seconds, wall(t1, t2));
  }
  if (absl::Status s = (*geometry)->status(); !s.ok()) return s;
  return report;
}

}  // namespace gonio::worker
