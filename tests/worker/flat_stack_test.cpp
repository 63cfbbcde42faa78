// A flat periodic stack is translation invariant (issue 9 item 5): TraceTask traces one ray tree
// and reuses it for every ray. These tests hold the reuse to tracing every ray (the tracer's
// behaviour before it, TraceOptions::reuse_flat_trees = false) within 1e-12, and check that a
// material that is not translation invariant is never reused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"

namespace gonio::worker {
namespace {

proto::Material Film(double index, double optical_thickness_nm) {
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(index);
  l->set_optical_thickness_nm(optical_thickness_nm);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  return m;
}

proto::SamplingPlan Plan(double theta, uint64_t rays) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(rays);
  return proto::WithDefaults(p);
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double theta,
                         bool reuse) {
  proto::Direction in;
  in.set_theta_deg(theta);
  in.set_phi_deg(30.0);
  TraceOptions opts;
  opts.threads = 2;
  opts.reuse_flat_trees = reuse;
  absl::StatusOr<proto::CaptureTree> tree = TraceTask(m, plan, 0, in, opts);
  EXPECT_TRUE(tree.ok()) << tree.status();
  return tree.ok() ? *tree : proto::CaptureTree();
}

// Largest absolute difference between two trees' energies and records; infinite when their
// record structure differs.
double Difference(const proto::CaptureTree& a, const proto::CaptureTree& b) {
  if (a.records_size() != b.records_size()) return INFINITY;
  double worst = 0.0;
  auto cmp = [&](const auto& x, const auto& y) {
    if (x.size() != y.size()) {
      worst = INFINITY;
      return;
    }
    for (int i = 0; i < x.size(); ++i) worst = std::max(worst, std::abs(x[i] - y[i]));
  };
  cmp(a.energy().reflected(), b.energy().reflected());
  cmp(a.energy().transmitted(), b.energy().transmitted());
  cmp(a.energy().absorbed(), b.energy().absorbed());
  cmp(a.energy().cut_off(), b.energy().cut_off());
  cmp(a.energy().lost(), b.energy().lost());
  for (int r = 0; r < a.records_size(); ++r) {
    const proto::CellRecord &x = a.records(r), &y = b.records(r);
    if (x.key() != y.key() || x.transmitted() != y.transmitted() ||
        x.ray_count() != y.ray_count()) {
      return INFINITY;
    }
    cmp(x.ratio(), y.ratio());
    cmp(x.variance(), y.variance());
  }
  return worst;
}

TEST(FlatStackTest, OneTreeServesEveryRayWithinRounding) {
  struct Case {
    std::string name;
    proto::Material m;
  };
  proto::Material glass;
  glass.add_layers()->set_index(1.5);
  glass.mutable_layers(0)->set_thickness_um(1000);
  glass.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  const Case cases[] = {{"thin film 310.5", Film(2.3, 310.5)}, {"glass pane", glass}};
  for (const Case& c : cases) {
    for (double theta : {0.0, 60.0, 85.0}) {
      const proto::SamplingPlan plan = Plan(theta, 1100);  // two chunks of rays
      const proto::CaptureTree every = Trace(c.m, plan, theta, false);
      const proto::CaptureTree once = Trace(c.m, plan, theta, true);
      ASSERT_GT(once.records_size(), 0);
      const double d = Difference(every, once);
      std::printf(
          "%s at %2.0f deg: %d records, R(bin 0) %.9f, max |reused - traced| %.2g, "
          "%.3f s traced, %.4f s reused\n",
          c.name.c_str(), theta, once.records_size(), once.energy().reflected(0), d,
          every.trace_seconds(), once.trace_seconds());
      // Tracing every ray carries its own rounding: exit points of magnitude the tile width,
      // accumulated over the hundreds of bounces of a grazing film, put ~1e-12 of noise into the
      // phases of each ray's sums (the reused tree has that rounding once, not averaged).
      EXPECT_LE(d, theta < 80.0 ? 1e-12 : 5e-12) << c.name << " at " << theta;
    }
  }
}

// Anything that breaks translation invariance -- here a rough top -- is traced ray by ray: the
// option must not change a byte.
TEST(FlatStackTest, RoughStacksAreNotReused) {
  proto::Material m = Film(1.5, 3000);
  m.set_tile_width_um(200);
  proto::GaussianRough* g = m.mutable_layers(0)->mutable_top()->mutable_gaussian();
  g->set_rms_height_um(0.05);
  g->set_correlation_length_um(20);
  g->set_seed(7);
  const proto::SamplingPlan plan = Plan(20, 300);
  proto::CaptureTree a = Trace(m, plan, 20, false), b = Trace(m, plan, 20, true);
  a.clear_trace_seconds();
  b.clear_trace_seconds();
  EXPECT_GT(a.records_size(), 1);
  EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString());
}

}  // namespace
}  // namespace gonio::worker
