// TraceTask: the ray trees of ray_tree.h on the geometry of geometry.h, chunk by chunk on TBB,
// and the per-angle capture tree of section 3.2.
#include "gonio/worker/tracer.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/capture_error.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/rounds.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/coherence.h"
#include "ray_tree.h"

namespace gonio::worker {
namespace {

// Rays per chunk. Fixed, so the grouping of sums (within a chunk in ray order, then chunks in
// order) and hence every bit of the result is independent of the thread count.
constexpr uint64_t kChunkRays = 1024;

absl::Status ValidateIncident(const proto::Direction& incident) {
  const double t = incident.theta_deg(), p = incident.phi_deg();
  if (!std::isfinite(t) || t < 0.0 || t >= 90.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("incident.theta_deg: must be in [0, 90) degrees, got ", t));
  }
  if (!std::isfinite(p)) {
    return absl::InvalidArgumentError(absl::StrCat("incident.phi_deg: must be finite, got ", p));
  }
  return absl::OkStatus();
}

// Rays [c * kChunkRays, min(rays, (c + 1) * kChunkRays)), in ray order.
void TraceChunk(const Task& task, uint64_t c, uint64_t rays, ChunkResult* out) {
  out->Reset(task.bins);
  RayTreeTracer tracer(task, out);
  const uint64_t end = std::min(rays, (c + 1) * kChunkRays);
  for (uint64_t r = c * kChunkRays; r < end; ++r) tracer.TraceIncident(r);
}

// Every ray of a translation-invariant task repeats `one` (the result of one incident ray): its
// exits go into `total` once, marked as standing for every ray (storage::ExitSamples::repeat),
// and the energy is summed as TraceChunk and the chunk loop sum it (per chunk in ray order, then
// chunks in order), so the result differs from tracing every ray by rounding only. Holding the
// copies instead cost as much as the rest of the task (their page faults and memcpy, and the
// capture tree's passes over 10^4 identical spectra).
// `progress` is called every 256 chunks as the traced path calls it after each wave, so a
// long replay can still be cancelled (a worker told to stop, a lease gone); false stops it.
bool Replay(const ChunkResult& one, uint64_t rays, int bins_in, ChunkResult* total,
            const std::function<bool(double)>& progress) {
  const storage::ExitSamples& s = one.samples;
  const size_t bins = static_cast<size_t>(bins_in);
  // The samples once, standing for every ray (ExitSamples::repeat): the capture tree counts them
  // `rays` times without the copies (which cost as much as the rest of the task).
  total->samples = s;
  total->samples.repeat = rays;
  ChunkResult chunk;
  uint64_t chunk_index = 0;
  for (uint64_t first = 0; first < rays; first += kChunkRays) {
    if (progress && ++chunk_index % 256 == 0 && !progress(static_cast<double>(first) / rays)) {
      return false;
    }
    chunk.Reset(bins_in);
    const uint64_t end = std::min(rays, first + kChunkRays);
    for (uint64_t r = first; r < end; ++r) {
      for (size_t i = 0; i < s.size(); ++i) {
        const double* p = &s.power[i * bins];
        std::vector<double>& sink = s.transmitted[i] ? chunk.transmitted : chunk.reflected;
        for (size_t b = 0; b < bins; ++b) sink[b] += p[b];
      }
      for (size_t b = 0; b < bins; ++b) {
        chunk.absorbed[b] += one.absorbed[b];
        chunk.cut_off[b] += one.cut_off[b];
        chunk.lost[b] += one.lost[b];
      }
      chunk.segments += one.segments;
    }
    for (size_t b = 0; b < bins; ++b) {
      total->reflected[b] += chunk.reflected[b];
      total->transmitted[b] += chunk.transmitted[b];
      total->absorbed[b] += chunk.absorbed[b];
      total->cut_off[b] += chunk.cut_off[b];
      total->lost[b] += chunk.lost[b];
    }
    total->segments += chunk.segments;
  }
  return true;
}

// The geometry of the last material traced in this process (issue 9, time to accuracy): a
// paint's height field, sphere placement and Embree scene cost ~0.3 s of one core per task, the
// same for every incident direction of a job (they depend on the material only), so a worker
// tracing a job's tasks one after another builds them once. The entry owns a copy of its
// material (MediumSpec points into it) and is keyed by the material's bytes; a build that fails
// is not kept, nor is a geometry whose Embree device has reported an error. Concurrent tasks of
// one material share it (SampleGeometry::Next is thread-safe).
struct OwnedGeometry {
  proto::Material material;  // what geometry's MediumSpecs point into: dies with it
  std::unique_ptr<SampleGeometry> geometry;
};
struct GeometryCache {
  std::mutex mu;
  std::string key;
  std::shared_ptr<const SampleGeometry> geometry;  // aliases an OwnedGeometry
};

absl::StatusOr<std::shared_ptr<const SampleGeometry>> GeometryFor(const proto::Material& material) {
  static GeometryCache* cache = new GeometryCache;  // never destroyed: no exit-order hazard
  std::string key;
  if (!material.SerializeToString(&key)) {
    return absl::InvalidArgumentError("material: cannot be serialised");
  }
  std::lock_guard<std::mutex> lock(cache->mu);
  if (cache->geometry && cache->key == key && cache->geometry->status().ok()) {
    return cache->geometry;
  }
  auto owned = std::make_shared<OwnedGeometry>();
  owned->material = material;
  absl::StatusOr<std::unique_ptr<SampleGeometry>> built = SampleGeometry::Build(owned->material);
  if (!built.ok()) return built.status();
  owned->geometry = *std::move(built);
  const SampleGeometry* g = owned->geometry.get();
  cache->geometry = std::shared_ptr<const SampleGeometry>(std::move(owned), g);
  cache->key = std::move(key);
  return cache->geometry;
}

// SubdivisionOptions of a plan: its own where set, else storage::kDefaultSubdivision's.
storage::SubdivisionOptions SubdivisionOf(const proto::SamplingPlan& plan) {
  storage::SubdivisionOptions sub = storage::kDefaultSubdivision;
  if (plan.subdivision_tolerance() > 0) sub.tolerance = plan.subdivision_tolerance();
  if (plan.min_rays_per_cell() > 0) sub.min_rays = plan.min_rays_per_cell();
  if (plan.max_level() > 0) sub.max_level = plan.max_level();
  return storage::SubdivisionFromPlan(plan, sub);
}

// After a round of `*rays` (issue 31 item 2): false when the records of `samples` have reached
// plan.target_error (storage::EstimateCaptureError) or the rays their limit; else the next
// round's total (storage::NextRoundRays, as the coordinator's rounds take it) into *rays and true.
bool MoreRays(const storage::ExitSamples& samples, const proto::SamplingPlan& plan,
              const proto::Material& material, const proto::Direction& incident, int bins,
              uint64_t* rays) {
  google::protobuf::RepeatedPtrField<proto::CellRecord> records;
  for (proto::CellRecord& rec : storage::BuildCaptureRecords(
           samples, *rays, SubdivisionOf(plan), storage::CaptureFrameFor(material, incident))) {
    *records.Add() = std::move(rec);
  }
  const uint64_t next =
      storage::NextRoundRays(plan, *rays, storage::EstimateCaptureError(records, bins).worst());
  if (next == 0) return false;
  *rays = next;
  return true;
}

// What TraceTask and TracePiece refuse before tracing (`plan` after proto::WithDefaults).
absl::Status ValidateInputs(const proto::Material& material, const proto::SamplingPlan& plan,
                            const proto::Direction& incident) {
  if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) return s;
  if (absl::Status s = proto::ValidatePlan(plan); !s.ok()) return s;
  if (absl::Status s = proto::ValidateMaterialOver(material, plan.min_nm(), plan.max_nm());
      !s.ok()) {
    return s;
  }
  if (plan.platelet_trees() && HasPerBinOptics(material)) {
    return absl::InvalidArgumentError(
        "plan.platelet_trees: face hits traced as ray trees take one index per film; with "
        "indices that vary or absorb (refractive_index) only the closed form is traced");
  }
  return ValidateIncident(incident);
}

void AddInto(std::vector<double>& total, const std::vector<double>& part) {
  for (size_t b = 0; b < total.size(); ++b) total[b] += part[b];
}

void AddEnergy(const ChunkResult& r, proto::EnergyBalance* e) {
  for (double v : r.reflected) e->add_reflected(v);
  for (double v : r.transmitted) e->add_transmitted(v);
  for (double v : r.absorbed) e->add_absorbed(v);
  for (double v : r.cut_off) e->add_cut_off(v);
  for (double v : r.lost) e->add_lost(v);
}

// A translation-invariant task (a flat stack): one tree traced once stands for `rays` rays
// (Replay) in `total`. RESOURCE_EXHAUSTED or CANCELLED naming the task.
absl::Status TraceFlat(const Task& task, uint32_t task_index, uint64_t rays,
                       const TraceOptions& options, ChunkResult* total) {
  ChunkResult one;
  one.Reset(task.bins);
  RayTreeTracer tracer(task, &one);
  tracer.TraceIncident(0);
  bool replayed = false;
  try {
    replayed = Replay(one, rays, task.bins, total, options.progress);
  } catch (const std::exception& e) {
    return absl::ResourceExhaustedError(absl::StrCat("task ", task_index, ": ", e.what()));
  }
  if (!replayed || (options.progress && !options.progress(1.0))) {
    return absl::CancelledError(absl::StrCat("task ", task_index, ": cancelled"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<proto::RoundPiece> TracePiece(const proto::Material& material,
                                             const proto::SamplingPlan& plan_in,
                                             uint32_t task_index, const proto::Direction& incident,
                                             uint64_t first_ray, uint64_t end_ray,
                                             const TraceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  if (absl::Status s = ValidateInputs(material, plan, incident); !s.ok()) return s;
  if (!storage::RoundsAsTasks(plan)) {
    return absl::InvalidArgumentError(
        "plan.target_error: a piece of a round needs a target error on a plain plan");
  }
  if (first_ray % kChunkRays != 0 || end_ray % kChunkRays != 0 || end_ray <= first_ray ||
      end_ray > proto::TargetErrorRays(plan, proto::kTargetErrorMaxDoublings)) {
    return absl::InvalidArgumentError(absl::StrCat("task.first_ray, end_ray: [", first_ray, ", ",
                                                   end_ray, ") is no piece of whole chunks of ",
                                                   kChunkRays, " rays within the plan's rounds"));
  }
  absl::StatusOr<std::shared_ptr<const SampleGeometry>> geometry = GeometryFor(material);
  if (!geometry.ok()) return geometry.status();
  const Task task = MakeTask(geometry->get(), material, plan, task_index, incident);
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  const uint64_t wave = static_cast<uint64_t>(threads) * 4;

  proto::RoundPiece piece;
  piece.set_task_index(task_index);
  piece.set_first_ray(first_ray);
  piece.set_end_ray(end_ray);
  ChunkResult total;
  total.Reset(task.bins);
  if (task.translation_invariant && options.reuse_flat_trees && first_ray == 0) {
    // As TraceTask: one tree standing for every ray; its energy as one entry, the sums of the
    // chunks in order (the coordinator adds it to zero: the same bits).
    if (absl::Status s = TraceFlat(task, task_index, end_ray, options, &total); !s.ok()) return s;
    AddEnergy(total, piece.add_chunk_energy());
  } else {
    const uint64_t begin = first_ray / kChunkRays, chunks = end_ray / kChunkRays;
    std::vector<ChunkResult> results;
    for (uint64_t first = begin; first < chunks; first += wave) {
      const uint64_t last = std::min(chunks, first + wave);
      results.assign(last - first, ChunkResult());
      try {
        arena.execute([&] {
          tbb::parallel_for(tbb::blocked_range<uint64_t>(first, last, 1),
                            [&](const tbb::blocked_range<uint64_t>& range) {
                              for (uint64_t c = range.begin(); c != range.end(); ++c) {
                                TraceChunk(task, c, end_ray, &results[c - first]);
                              }
                            });
        });
      } catch (const std::exception& e) {
        return absl::ResourceExhaustedError(absl::StrCat("task ", task_index, ": ", e.what()));
      }
      for (const ChunkResult& r : results) {  // chunk order: deterministic
        total.samples.Append(r.samples);
        AddEnergy(r, piece.add_chunk_energy());
        total.segments += r.segments;
      }
      results.clear();
      if (options.progress &&
          !options.progress(double((last - begin) * kChunkRays) / double(end_ray - first_ray))) {
        return absl::CancelledError(absl::StrCat("task ", task_index, ": cancelled"));
      }
    }
  }
  if (absl::Status s = (*geometry)->status(); !s.ok()) return s;
  absl::StatusOr<std::string> exits = storage::PackExits(total.samples);
  if (!exits.ok()) return exits.status();
  piece.set_exits(*std::move(exits));
  piece.set_segments(total.segments);
  piece.set_trace_seconds(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return piece;
}

absl::StatusOr<proto::CaptureTree> TraceTask(const proto::Material& material,
                                             const proto::SamplingPlan& plan_in,
                                             uint32_t task_index, const proto::Direction& incident,
                                             const TraceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  if (absl::Status s = ValidateInputs(material, plan, incident); !s.ok()) return s;

  absl::StatusOr<std::shared_ptr<const SampleGeometry>> geometry = GeometryFor(material);
  if (!geometry.ok()) return geometry.status();

  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const Task task = MakeTask(geometry->get(), material, plan, task_index, incident);

  // Issue 31 item 2: with a target error, rounds of whole chunks, each taking the rays the last
  // one's error asks for, until the capture's own error is at most the target (MoreRays).
  const double target_error = plan.target_error();
  static_assert(proto::kTargetErrorRoundRays % kChunkRays == 0, "rounds of whole chunks");
  uint64_t rays = target_error > 0 ? proto::TargetErrorRays(plan, 0) : plan.rays();
  uint64_t chunks = (rays + kChunkRays - 1) / kChunkRays;
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  const uint64_t wave = static_cast<uint64_t>(threads) * 4;  // chunks between progress calls

  ChunkResult total;
  total.Reset(task.bins);
  // A translation-invariant task (a flat stack): one tree serves every ray.
  const bool reuse = task.translation_invariant && options.reuse_flat_trees;
  if (reuse) {
    if (absl::Status s = TraceFlat(task, task_index, rays, options, &total); !s.ok()) return s;
  }
  std::vector<ChunkResult> results;
  for (uint64_t first = 0; !reuse && first < chunks; first += wave) {
    const uint64_t last = std::min(chunks, first + wave);
    results.assign(last - first, ChunkResult());
    try {
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<uint64_t>(first, last, 1),
                          [&](const tbb::blocked_range<uint64_t>& range) {
                            for (uint64_t c = range.begin(); c != range.end(); ++c) {
                              TraceChunk(task, c, rays, &results[c - first]);
                            }
                          });
      });
    } catch (const std::exception& e) {  // e.g. out of memory: fail the task, not the worker
      return absl::ResourceExhaustedError(absl::StrCat("task ", task_index, ": ", e.what()));
    }
    for (const ChunkResult& r : results) {  // chunk order: deterministic
      total.samples.Append(r.samples);
      AddInto(total.reflected, r.reflected);
      AddInto(total.transmitted, r.transmitted);
      AddInto(total.absorbed, r.absorbed);
      AddInto(total.cut_off, r.cut_off);
      AddInto(total.lost, r.lost);
      total.segments += r.segments;
    }
    results.clear();
    if (options.progress &&
        !options.progress(static_cast<double>(std::min(rays, last * kChunkRays)) / rays)) {
      return absl::CancelledError(absl::StrCat("task ", task_index, ": cancelled"));
    }
    if (target_error > 0 && last == chunks &&
        MoreRays(total.samples, plan, material, incident, task.bins, &rays)) {
      chunks = (rays + kChunkRays - 1) / kChunkRays;
      first = last - wave;  // the loop's step lands on `last` (unsigned: modulo 2^64)
    }
  }
  if (absl::Status s = (*geometry)->status(); !s.ok()) return s;

  storage::SubdivisionOptions sub = storage::kDefaultSubdivision;
  if (plan.subdivision_tolerance() > 0) sub.tolerance = plan.subdivision_tolerance();
  if (plan.min_rays_per_cell() > 0) sub.min_rays = plan.min_rays_per_cell();
  if (plan.max_level() > 0) sub.max_level = plan.max_level();

  proto::CaptureTree tree;
  tree.set_task_index(task_index);
  *tree.mutable_incident() = incident;
  tree.set_rays(rays);
  for (const proto::WavelengthBin& b : bins) tree.add_wavelength_nm(b.center_nm);
  for (proto::CellRecord& rec :
       storage::BuildCaptureRecords(total.samples, rays, storage::SubdivisionFromPlan(plan, sub),
                                    storage::CaptureFrameFor(material, incident))) {
    *tree.add_records() = std::move(rec);
  }
  proto::EnergyBalance* e = tree.mutable_energy();
  const double inv = 1.0 / static_cast<double>(rays);
  for (int b = 0; b < task.bins; ++b) {
    e->add_reflected(total.reflected[b] * inv);
    e->add_transmitted(total.transmitted[b] * inv);
    e->add_absorbed(total.absorbed[b] * inv);
    e->add_cut_off(total.cut_off[b] * inv);
    e->add_lost(total.lost[b] * inv);
  }
  tree.set_segments(total.segments);
  tree.set_trace_seconds(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return tree;
}

}  // namespace gonio::worker
