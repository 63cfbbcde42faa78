// A capture's own error (storage/capture_error.h) and the rounds of SamplingPlan.target_error
// (issue 31 item 2): the estimate against its closed form on records made by hand; on a traced
// paint it falls as 1 / sqrt(rays) (the Monte Carlo law); and a task with a target stops at the
// first round whose error is at most the target, as a plan of exactly that many rays traces it,
// byte for byte.
#include "gonio/storage/capture_error.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/rounds.h"
#include "gonio/storage/sphere.h"
#include "gonio/worker/tracer.h"

namespace gonio::storage {
namespace {

proto::CellRecord Record(std::vector<double> ratio, std::vector<double> variance) {
  proto::CellRecord r;
  r.set_key(ChildKey(RootKey(0), 0));
  for (double v : ratio) r.add_ratio(v);
  for (double v : variance) r.add_variance(v);
  return r;
}

TEST(CaptureError, ClosedFormOnRecordsByHand) {
  google::protobuf::RepeatedPtrField<proto::CellRecord> records;
  // Bin 2 is nearly black (below kErrorBinShare of the brightest) and noisy: not in the worst.
  *records.Add() = Record({0.2, 0.1, 1e-5}, {4e-4, 1e-4, 1e-8});
  *records.Add() = Record({0.1, 0.05, 0.0}, {1e-4, 2.5e-5, 0.0});
  const CaptureError e = EstimateCaptureError(records, 3);
  ASSERT_EQ(e.albedo.size(), 3u);
  EXPECT_NEAR(e.albedo[0], std::sqrt(5e-4) / 0.3, 1e-12);
  EXPECT_NEAR(e.albedo[1], std::sqrt(1.25e-4) / 0.15, 1e-12);
  EXPECT_NEAR(e.albedo[2], 1e-4 / 1e-5, 1e-9);
  EXPECT_NEAR(e.albedo_worst, std::sqrt(5e-4) / 0.3, 1e-12);
  // Half the flux is in the first record alone: its sqrt(mean variance) / mean ratio.
  const double f = (0.2 + 0.1 + 1e-5) / 3, v = (4e-4 + 1e-4 + 1e-8) / 3;
  EXPECT_NEAR(e.records, std::sqrt(v) / f, 1e-12);
  // The point values: sqrt(2 pi sum_c variance_c / omega_c) / sum_c ratio_c per bin (bins 0 and
  // 1; bin 2 below kErrorBinShare), RMS over them. Both records are the first level-1 cell.
  const double omega = CellSolidAngle(records[0].key());
  const double p0 = std::sqrt(2 * M_PI * 5e-4 / omega) / 0.3,
               p1 = std::sqrt(2 * M_PI * 1.25e-4 / omega) / 0.15;
  EXPECT_NEAR(e.points, std::sqrt((p0 * p0 + p1 * p1) / 2), 1e-12);
  EXPECT_DOUBLE_EQ(e.worst(), std::max(e.albedo_worst, e.points));
}

proto::Material Paint() {
  absl::StatusOr<proto::Material> m = proto::LoadMaterialFile(
      std::string(GONIO_SOURCE_DIR) + "/client/presets/paint-rough-3.textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

absl::StatusOr<proto::CaptureTree> Trace(const proto::Material& m, proto::SamplingPlan p) {
  p.add_theta_deg(30);
  p.set_wavelengths(20);
  p = proto::WithDefaults(p);
  worker::TraceOptions o;
  o.threads = 2;
  absl::StatusOr<proto::CaptureTree> t =
      worker::TraceTask(m, p, 0, proto::IncidentDirections(p).at(0), o);
  if (t.ok()) t->clear_trace_seconds();
  return t;
}

TEST(CaptureError, AlbedoErrorFallsAsOneOverRootRays) {
  const proto::Material m = Paint();
  proto::SamplingPlan small, large;
  small.set_rays(2048);
  large.set_rays(8192);
  absl::StatusOr<proto::CaptureTree> a = Trace(m, small), b = Trace(m, large);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  const CaptureError ea = EstimateCaptureError(a->records(), 20);
  const CaptureError eb = EstimateCaptureError(b->records(), 20);
  double mean_ratio = 0;
  for (int k = 0; k < 20; ++k) mean_ratio += ea.albedo[k] / eb.albedo[k] / 20;
  std::printf("albedo error 2048 rays %.4f, 8192 rays %.4f (worst bins); mean ratio %.3f (law 2)\n",
              ea.albedo_worst, eb.albedo_worst, mean_ratio);
  EXPECT_NEAR(mean_ratio, 2.0, 0.3);
}

TEST(CaptureError, TargetErrorStopsAtTheFirstRoundBelowIt) {
  const proto::Material m = Paint();
  proto::SamplingPlan p;
  p.set_rays(1000);  // the first round: 1024
  p.set_target_error(0.06);
  absl::StatusOr<proto::CaptureTree> t = Trace(m, p);
  ASSERT_TRUE(t.ok()) << t.status();
  const double reached = EstimateCaptureError(t->records(), 20).worst();
  std::printf("target 0.06: %llu rays, error %.4f\n", static_cast<unsigned long long>(t->rays()),
              reached);
  EXPECT_LE(reached, 0.06);
  EXPECT_GT(t->rays(), 1024u);
  // The rounds as the coordinator runs them (issue 31 item 2): pieces traced apart
  // (worker::TracePiece), joined in ray order (storage::MergeRoundPieces). The round before the
  // last had not reached the target; the last gives the task's tree byte for byte.
  proto::SamplingPlan plan = p;
  plan.add_theta_deg(30);
  plan.set_wavelengths(20);
  plan = proto::WithDefaults(plan);
  const proto::Direction in = proto::IncidentDirections(plan).at(0);
  worker::TraceOptions o;
  o.threads = 2;
  std::vector<proto::RoundPiece> pieces;
  bool done = false;
  uint64_t rays = proto::TargetErrorRays(plan, 0), traced = 0;
  for (int round = 0; !done && round < 64; ++round) {
    for (const RayRange& r : RoundPieces(plan, traced, rays)) {
      absl::StatusOr<proto::RoundPiece> piece =
          worker::TracePiece(m, plan, 0, in, r.first_ray, r.end_ray, o);
      ASSERT_TRUE(piece.ok()) << piece.status();
      pieces.push_back(*std::move(piece));
    }
    traced = rays;
    absl::StatusOr<RoundMerge> merged = MergeRoundPieces(m, plan, 0, in, pieces);
    ASSERT_TRUE(merged.ok()) << merged.status();
    std::printf("round %d: %llu rays in %zu pieces, error %.4f, next %llu\n", round,
                static_cast<unsigned long long>(merged->tree.rays()), pieces.size(), merged->error,
                static_cast<unsigned long long>(merged->next_rays));
    if (merged->tree.rays() < t->rays()) {
      EXPECT_GT(merged->error, 0.06);
      // The next round asks for what the 1 / sqrt(rays) law says reaches the target, +10%, in
      // whole rounds' units, at least one more and at most 4x.
      const double want =
          std::min(4.0 * double(rays), double(rays) * std::pow(merged->error / 0.06, 2) * 1.1);
      const uint64_t unit = proto::kTargetErrorRoundRays;
      EXPECT_EQ(merged->next_rays,
                std::max<uint64_t>(rays + unit, uint64_t(std::ceil(want / unit)) * unit));
      rays = merged->next_rays;
      continue;
    }
    done = true;
    EXPECT_EQ(merged->next_rays, 0u);
    merged->tree.clear_trace_seconds();
    EXPECT_TRUE(merged->tree.SerializeAsString() == t->SerializeAsString());
  }
  EXPECT_TRUE(done);
  // Pieces out of ray order are refused, not merged in arrival order.
  if (pieces.size() >= 3) {
    std::swap(pieces[1], pieces[2]);
    EXPECT_FALSE(MergeRoundPieces(m, plan, 0, in, pieces).ok());
  }
  // The same seed and target: the same bytes; a target already met: the first round only.
  absl::StatusOr<proto::CaptureTree> again = Trace(m, p);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->SerializeAsString() == t->SerializeAsString());
  p.set_target_error(0.9);
  absl::StatusOr<proto::CaptureTree> loose = Trace(m, p);
  ASSERT_TRUE(loose.ok()) << loose.status();
  EXPECT_EQ(loose->rays(), 1024u);
}

TEST(CaptureError, TargetErrorIsValidated) {
  proto::SamplingPlan p;
  p.set_target_error(1.5);
  absl::Status s = proto::ValidatePlan(proto::WithDefaults(p));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("target_error"), std::string::npos) << s;
  p.set_target_error(0.05);
  p.set_rays(proto::kMaxRays);
  s = proto::ValidatePlan(proto::WithDefaults(p));
  EXPECT_NE(s.message().find("past the limit"), std::string::npos) << s;
}

}  // namespace
}  // namespace gonio::storage
