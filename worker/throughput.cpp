#include "gonio/worker/throughput.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <memory>
#include <vector>

#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "ray_tree.h"

namespace gonio::worker {

absl::StatusOr<ThroughputReport> MeasureThroughput(const proto::Material& material,
                                                   const proto::SamplingPlan& plan_in,
                                                   const proto::Direction& incident, int repeats) {
  if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) return s;
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  if (absl::Status s = proto::ValidatePlan(plan); !s.ok()) return s;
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
  report.tracer_seconds = report.embree_seconds = std::numeric_limits<double>::infinity();
  for (int k = 0; k < std::max(1, repeats); ++k) {
    ChunkResult out;
    out.Reset(task.bins);
    RayTreeTracer tracer(task, &out);
    const auto t0 = Clock::now();
    for (uint64_t r = 0; r < report.rays; ++r) tracer.TraceIncident(r);
    const auto t1 = Clock::now();
    report.raw_hits = (*geometry)->CastRaw(segments);
    const auto t2 = Clock::now();
    report.tracer_seconds =
        std::min(report.tracer_seconds, std::chrono::duration<double>(t1 - t0).count());
    report.embree_seconds =
        std::min(report.embree_seconds, std::chrono::duration<double>(t2 - t1).count());
  }
  if (absl::Status s = (*geometry)->status(); !s.ok()) return s;
  return report;
}

}  // namespace gonio::worker
