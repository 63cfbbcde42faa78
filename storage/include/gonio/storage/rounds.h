// Rounds of a target-error plan as tasks of their own (issue 31 item 2): a worker traces a piece
// of a direction's rays and returns their exits; the coordinator appends the pieces in ray order,
// builds the direction's capture tree and decides whether it needs another round.
#ifndef GONIO_STORAGE_ROUNDS_H_
#define GONIO_STORAGE_ROUNDS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"
#include "gonio/service.pb.h"
#include "gonio/storage/capture_tree.h"

namespace gonio::storage {

// Whether the coordinator schedules the plan's rounds as tasks (pieces): a target error on a
// plain (not polarimetric) plan. A polarimetric plan's rounds run inside its one task.
bool RoundsAsTasks(const proto::SamplingPlan& plan);

// The exits of a piece in a flat binary layout (host byte order, doubles as IEEE 754: the
// coordinator and its workers share an architecture). Samples with Mueller matrices are refused.
absl::StatusOr<std::string> PackExits(const ExitSamples& samples);
// The exits of a piece of rays [first_ray, end_ray) with `bins` bins: INVALID_ARGUMENT naming
// what is wrong for bytes that do not parse, a source outside the piece, or a power or direction
// that is not finite.
absl::StatusOr<ExitSamples> UnpackExits(std::string_view bytes, int bins, uint64_t first_ray,
                                        uint64_t end_ray);

// The rays a direction takes next after a round of `rays` whose error was `error` (issue 31):
// 0 when error <= plan.target_error or `rays` is the plan's limit,
// proto::TargetErrorRays(plan, proto::kTargetErrorMaxDoublings) (64 x the first round); else
// what the Monte Carlo law (error ~ 1 / sqrt(rays)) says reaches the target with 10% to spare,
// rays (error / target)^2 x 1.1, rounded up to whole kTargetErrorRoundRays, at least one of them
// more and at most 4 x rays, within the limit. The first round is TargetErrorRays(plan, 0).
uint64_t NextRoundRays(const proto::SamplingPlan& plan, uint64_t rays, double error);

// The pieces of the rays [first_ray, end_ray) of a round: at most TargetErrorRays(plan, 0) rays
// each (the first round's), in ray order.
struct RayRange {
  uint64_t first_ray = 0, end_ray = 0;
};
std::vector<RayRange> RoundPieces(const proto::SamplingPlan& plan, uint64_t first_ray,
                                  uint64_t end_ray);

// The direction's capture tree after the pieces so far (every round's, in ray order, contiguous
// from ray 0): the tree worker::TraceTask gives for the same rays, byte for byte (trace_seconds
// aside: the pieces' sum), its error (storage/capture_error.h: CaptureError::worst) and the rays
// to take next (NextRoundRays; 0: the direction is done). Pieces that do not tile the rays from 0
// are INVALID_ARGUMENT.
struct RoundMerge {
  proto::CaptureTree tree;
  double error = 0.0;
  uint64_t next_rays = 0;
};
absl::StatusOr<RoundMerge> MergeRoundPieces(const proto::Material& material,
                                            const proto::SamplingPlan& plan, uint32_t task_index,
                                            const proto::Direction& incident,
                                            const std::vector<proto::RoundPiece>& pieces);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_ROUNDS_H_
