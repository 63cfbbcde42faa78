// TraceTask's contract: deterministic whatever the thread count, bad input refused by status,
// cancellation through the progress callback.
#include "gonio/worker/tracer.h"

#include <gtest/gtest.h>

#include <string>

#include "gonio/proto/plan.h"

namespace gonio::worker {
namespace {

// A clear layer over a Lambertian reflector: every ray scatters into its own random directions,
// so the tree depends on every draw of every ray's random stream.
proto::Material ClearCoatOverLambertian() {
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(1.5);
  l->set_thickness_um(30);
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  proto::Spectrum* s = m.mutable_backing()->mutable_reflectance();
  s->add_wavelength_nm(380);
  s->add_value(0.3);
  s->add_wavelength_nm(780);
  s->add_value(0.8);
  return m;
}

proto::SamplingPlan Plan(uint64_t rays, uint64_t seed = 0) {
  proto::SamplingPlan p;
  p.add_theta_deg(30);
  p.set_rays(rays);
  p.set_seed(seed);
  return proto::WithDefaults(p);
}

proto::Direction Incident(double theta) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(0);
  return d;
}

std::string Bytes(proto::CaptureTree t) {
  t.set_trace_seconds(0);  // wall time, the only field allowed to differ
  return t.SerializeAsString();
}

TEST(TracerTest, OneAndTwoThreadsGiveByteIdenticalTrees) {
  const proto::Material m = ClearCoatOverLambertian();
  const proto::SamplingPlan plan = Plan(5000);  // several chunks of rays
  TraceOptions one, two;
  one.threads = 1;
  two.threads = 2;
  absl::StatusOr<proto::CaptureTree> a = TraceTask(m, plan, 3, Incident(30), one);
  absl::StatusOr<proto::CaptureTree> b = TraceTask(m, plan, 3, Incident(30), two);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_GT(a->records_size(), 4);
  EXPECT_EQ(a->rays(), 5000u);
  EXPECT_EQ(a->task_index(), 3u);
  EXPECT_EQ(Bytes(*a), Bytes(*b));

  // The stream really matters: another task index (another seed) gives another tree.
  absl::StatusOr<proto::CaptureTree> c = TraceTask(m, plan, 4, Incident(30), two);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(Bytes(*a), Bytes(*c));
}

TEST(TracerTest, NegativeThicknessIsInvalidArgumentNamingTheField) {
  proto::Material m;
  m.add_layers()->set_index(1.5);
  m.mutable_layers(0)->set_thickness_um(-1);
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, Plan(10), 0, Incident(0));
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("layers[0].thickness_um", 0), 0u) << t.status();
}

TEST(TracerTest, BadPlanAndIncidentAreInvalidArgument) {
  proto::Material m;
  proto::SamplingPlan zero = Plan(10);
  zero.set_rays(0);
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, zero, 0, Incident(0));
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("plan.rays", 0), 0u) << t.status();

  proto::SamplingPlan splits = Plan(10);
  splits.set_scatter_splits(65);
  t = TraceTask(m, splits, 0, Incident(0));
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("plan.scatter_splits", 0), 0u) << t.status();
  splits = Plan(10);
  splits.set_platelet_splits(65);
  t = TraceTask(m, splits, 0, Incident(0));
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("plan.platelet_splits", 0), 0u) << t.status();

  t = TraceTask(m, Plan(10), 0, Incident(90));
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("incident.theta_deg", 0), 0u) << t.status();

  proto::Material rough;
  rough.add_layers()->set_index(1.5);
  rough.mutable_layers(0)->set_thickness_um(1);
  rough.mutable_layers(0)->mutable_top()->mutable_gaussian()->set_rms_height_um(1);
  t = TraceTask(rough, Plan(10), 0, Incident(0));
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(t.status().message()).rfind("layers[0].top.gaussian", 0), 0u);
}

TEST(TracerTest, ProgressReportsAndCancels) {
  const proto::Material m = ClearCoatOverLambertian();
  TraceOptions opts;
  opts.threads = 1;
  double last = 0.0;
  int calls = 0;
  opts.progress = [&](double f) {
    EXPECT_GE(f, last);
    last = f;
    ++calls;
    return true;
  };
  ASSERT_TRUE(TraceTask(m, Plan(9000), 0, Incident(30), opts).ok());
  EXPECT_GE(calls, 2);
  EXPECT_DOUBLE_EQ(last, 1.0);

  opts.progress = [](double) { return false; };
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, Plan(9000), 0, Incident(30), opts);
  EXPECT_EQ(t.status().code(), absl::StatusCode::kCancelled);
}

// Bad microstructures (issue 4's fields) are refused with INVALID_ARGUMENT whose message starts
// with the field's path, by validation or, for what only placement can tell, by the tracer.
TEST(TracerTest, BadMicrostructureIsInvalidArgumentNamingTheField) {
  auto base = [] {
    proto::Material m;
    m.set_tile_width_um(200);
    proto::Layer* l = m.add_layers();
    l->set_index(1.3);
    l->set_thickness_um(100);
    m.mutable_backing()->set_kind(proto::Backing::BLACK);
    return m;
  };
  auto rough = [&](double rms, double ell) {
    proto::Material m = base();
    m.mutable_layers(0)->mutable_top()->mutable_gaussian()->set_rms_height_um(rms);
    m.mutable_layers(0)->mutable_top()->mutable_gaussian()->set_correlation_length_um(ell);
    return m;
  };
  auto spheres = [&](double d, double fraction) {
    proto::Material m = base();
    m.mutable_layers(0)->mutable_spheres()->set_diameter_um(d);
    m.mutable_layers(0)->mutable_spheres()->set_index(2.0);
    if (fraction > 0) m.mutable_layers(0)->mutable_spheres()->set_volume_fraction(fraction);
    return m;
  };
  auto platelets = [&](double mica_min, double mica_max, double tilt) {
    proto::Material m = base();
    proto::Platelets* p = m.mutable_layers(0)->mutable_platelets();
    p->set_width_um(20);
    p->set_coating_optical_thickness_nm(310);
    p->set_coating_index(2.3);
    p->set_mica_index(1.58);
    p->set_mica_min_thickness_nm(mica_min);
    p->set_mica_max_thickness_nm(mica_max);
    p->set_tilt_sigma_deg(tilt);
    p->set_count(10);
    return m;
  };
  proto::Material thin = rough(3, 20);
  thin.mutable_layers(0)->set_thickness_um(12);
  proto::Material fine = rough(0.1, 0.5);  // 200 um / 0.5 um: a grid of 3200 points a side
  const struct {
    proto::Material m;
    const char* field;
  } cases[] = {
      {rough(1, 0), "layers[0].top.gaussian.correlation_length_um"},
      {rough(30, 20), "layers[0].top.gaussian.rms_height_um"},
      {fine, "layers[0].top.gaussian.correlation_length_um"},
      {thin, "layers[0].thickness_um"},
      {spheres(20, 0), "layers[0].spheres.count"},
      {spheres(150, 0.1), "layers[0].spheres.diameter_um"},
      {spheres(20, 0.7), "layers[0].spheres.volume_fraction"},
      {spheres(20, 0.55), "layers[0].spheres: "},  // cannot be packed that densely
      {platelets(100, 50, 5), "layers[0].platelets.mica_max_thickness_nm"},
      {platelets(10, 300, 60), "layers[0].platelets.tilt_sigma_deg"},
  };
  for (const auto& c : cases) {
    absl::StatusOr<proto::CaptureTree> t = TraceTask(c.m, Plan(10), 0, Incident(0));
    ASSERT_FALSE(t.ok()) << c.field;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument) << t.status();
    EXPECT_EQ(std::string(t.status().message()).rfind(c.field, 0), 0u) << t.status();
  }
}

}  // namespace
}  // namespace gonio::worker
