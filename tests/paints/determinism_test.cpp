// Determinism: a task's capture tree is a pure function of (material, plan, task index); the
// thread count must not change a byte (rays are traced in fixed chunks, combined in ray order).
// Checked on a paint with both of the section 4 random structures: a Gaussian rough top and
// pigment spheres, over several chunks of rays.
#include <gtest/gtest.h>

#include <cstdio>

#include "paint_util.h"

namespace gonio::paints {
namespace {

proto::CaptureTree Stripped(proto::CaptureTree t) {
  t.clear_trace_seconds();  // wall time, the one field allowed to differ
  return t;
}

TEST(Determinism, OneAndTwoThreadsGiveByteIdenticalTrees) {
  absl::StatusOr<proto::Material> m = Preset("paint-rough-3");
  ASSERT_TRUE(m.ok()) << m.status();
  const proto::SamplingPlan plan = OnePlan(30.0, 2500, 20);  // three chunks of 1024 rays
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> one = Trace(*m, plan, 1, 3);
  ASSERT_TRUE(one.ok()) << one.status();
  absl::StatusOr<proto::CaptureTree> two = Trace(*m, plan, 2, 3);
  ASSERT_TRUE(two.ok()) << two.status();
  std::printf("paint-rough-3: 2 x %llu rays in %.1f s, %d records, %llu segments\n",
              static_cast<unsigned long long>(plan.rays()), SecondsSince(start),
              one->records_size(), static_cast<unsigned long long>(one->segments()));
  ASSERT_GT(one->records_size(), 0);
  const std::string a = Stripped(*one).SerializeAsString();
  const std::string b = Stripped(*two).SerializeAsString();
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b) << "capture trees differ between 1 and 2 threads";
  // A different task index is a different random stream: the trees must differ.
  absl::StatusOr<proto::CaptureTree> other = Trace(*m, plan, 2, 4);
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_NE(Stripped(*other).SerializeAsString(), a);
}

}  // namespace
}  // namespace gonio::paints
